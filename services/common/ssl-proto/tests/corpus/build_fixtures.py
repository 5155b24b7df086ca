#!/usr/bin/env python3
"""Builds the hand-assembled fixtures of the SSL conformance corpus.

Standard library only; no protobuf package, no project code.  Every fixture is
one datagram payload (one serialized SSL_WrapperPacket, TrackerWrapperPacket,
Referee or grSim_Packet) assembled from the protobuf wire format by hand:

    tag = field_number << 3 | wire_type
    wire types: 0 varint, 1 fixed64 (little-endian), 2 length-delimited,
                5 fixed32 (little-endian)
    proto2 explicit presence: a set field is written even when it is 0
    negative int32/int64/enum: 10-byte two's-complement varint
    sint64: zigzag varint
    packed repeated: one length-delimited field holding the varints

Fields are written in ascending field-number order, because that is what all
real producers' serializers do (C++ libprotobuf for ssl-vision, grSim and the
ER-Force simulator; Java protobuf for TIGERs; protobuf-go for the game
controller, whose internal/impl/codec_message.go sorts orderedCoderFields by
number).  Repeated entries keep the order the producer appends them.

The schemas below are transcribed from the upstream .proto files, verbatim
copies of which are in ./proto/ (see README.md for repository, path, commit).
The values are taken from, or follow, the producer source code cited per
fixture in README.md.

Usage:
    python3 build_fixtures.py            # (re)write *.bin and expected.json
    python3 build_fixtures.py --check    # verify files on disk are up to date
    python3 build_fixtures.py --dump X.bin   # schema-less wire dump of a file

expected.json holds, per fixture, the message as the producer meant it, with
every float/ double already rounded to what the wire carries (float32 values
printed as the exact double of the float32), enums as numbers.  It is derived
from the same tables that produce the bytes; it is documentation for tests,
not an independent decode.
"""

import json
import math
import os
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

# ---------------------------------------------------------------------------
# Wire-format primitives
# ---------------------------------------------------------------------------

U64 = (1 << 64) - 1


def varint(n):
    if n < 0:
        n &= U64  # two's complement, 10 bytes
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def tag(field, wire_type):
    return varint(field << 3 | wire_type)


def zigzag64(n):
    return (n << 1) ^ (n >> 63)


def f32(x):
    """The value a float32 field carries for x (round to nearest)."""
    return struct.unpack('<f', struct.pack('<f', x))[0]


def fmul(a, b):
    """float * float evaluated in float32 (exact product, one rounding)."""
    return f32(f32(a) * f32(b))


def fdiv(a, b):
    return f32(f32(a) / f32(b))


def fadd(a, b):
    return f32(f32(a) + f32(b))


# ---------------------------------------------------------------------------
# Schemas, transcribed from the upstream .proto files in ./proto/
#   (name, number, type, label)   label: opt | req | rep | packed
#   type: scalar name, ('enum', Name) or a message name
# ---------------------------------------------------------------------------

SCHEMAS = {
    # proto/ssl-vision/messages_robocup_ssl_wrapper.proto
    'SSL_WrapperPacket': [
        ('detection', 1, 'SSL_DetectionFrame', 'opt'),
        ('geometry', 2, 'SSL_GeometryData', 'opt'),
        ('source', 3, 'enum', 'opt'),  # SSL_Source, added 2026-03-01
    ],
    # proto/ssl-vision/messages_robocup_ssl_detection.proto
    'SSL_DetectionFrame': [
        ('frame_number', 1, 'uint32', 'req'),
        ('t_capture', 2, 'double', 'req'),
        ('t_sent', 3, 'double', 'req'),
        ('camera_id', 4, 'uint32', 'req'),
        ('balls', 5, 'SSL_DetectionBall', 'rep'),
        ('robots_yellow', 6, 'SSL_DetectionRobot', 'rep'),
        ('robots_blue', 7, 'SSL_DetectionRobot', 'rep'),
        ('t_capture_camera', 8, 'double', 'opt'),
    ],
    'SSL_DetectionBall': [
        ('confidence', 1, 'float', 'req'),
        ('area', 2, 'uint32', 'opt'),
        ('x', 3, 'float', 'req'),
        ('y', 4, 'float', 'req'),
        ('z', 5, 'float', 'opt'),
        ('pixel_x', 6, 'float', 'req'),
        ('pixel_y', 7, 'float', 'req'),
    ],
    'SSL_DetectionRobot': [
        ('confidence', 1, 'float', 'req'),
        ('robot_id', 2, 'uint32', 'opt'),
        ('x', 3, 'float', 'req'),
        ('y', 4, 'float', 'req'),
        ('orientation', 5, 'float', 'opt'),
        ('pixel_x', 6, 'float', 'req'),
        ('pixel_y', 7, 'float', 'req'),
        ('height', 8, 'float', 'opt'),
    ],
    # proto/ssl-vision/messages_robocup_ssl_geometry.proto
    'Vector2f': [('x', 1, 'float', 'req'), ('y', 2, 'float', 'req')],
    'SSL_FieldLineSegment': [
        ('name', 1, 'string', 'req'),
        ('p1', 2, 'Vector2f', 'req'),
        ('p2', 3, 'Vector2f', 'req'),
        ('thickness', 4, 'float', 'req'),
        ('type', 5, 'enum', 'opt'),
    ],
    'SSL_FieldCircularArc': [
        ('name', 1, 'string', 'req'),
        ('center', 2, 'Vector2f', 'req'),
        ('radius', 3, 'float', 'req'),
        ('a1', 4, 'float', 'req'),
        ('a2', 5, 'float', 'req'),
        ('thickness', 6, 'float', 'req'),
        ('type', 7, 'enum', 'opt'),
    ],
    'SSL_GeometryFieldSize': [
        ('field_length', 1, 'int32', 'req'),
        ('field_width', 2, 'int32', 'req'),
        ('goal_width', 3, 'int32', 'req'),
        ('goal_depth', 4, 'int32', 'req'),
        ('boundary_width', 5, 'int32', 'req'),
        ('field_lines', 6, 'SSL_FieldLineSegment', 'rep'),
        ('field_arcs', 7, 'SSL_FieldCircularArc', 'rep'),
        ('penalty_area_depth', 8, 'int32', 'opt'),
        ('penalty_area_width', 9, 'int32', 'opt'),
        ('center_circle_radius', 10, 'int32', 'opt'),
        ('line_thickness', 11, 'int32', 'opt'),
        ('goal_center_to_penalty_mark', 12, 'int32', 'opt'),
        ('goal_height', 13, 'int32', 'opt'),
        ('ball_radius', 14, 'float', 'opt'),
        ('max_robot_radius', 15, 'float', 'opt'),
        ('boundary_width_goal_line', 16, 'int32', 'opt'),  # added 2026-03-10
        ('goal_substitution_area_width', 17, 'int32', 'opt'),  # added 2026-03-10
    ],
    'SSL_GeometryCameraCalibration': [
        ('camera_id', 1, 'uint32', 'req'),
        ('focal_length', 2, 'float', 'req'),
        ('principal_point_x', 3, 'float', 'req'),
        ('principal_point_y', 4, 'float', 'req'),
        ('distortion', 5, 'float', 'req'),
        ('q0', 6, 'float', 'req'),
        ('q1', 7, 'float', 'req'),
        ('q2', 8, 'float', 'req'),
        ('q3', 9, 'float', 'req'),
        ('tx', 10, 'float', 'req'),
        ('ty', 11, 'float', 'req'),
        ('tz', 12, 'float', 'req'),
        ('derived_camera_world_tx', 13, 'float', 'opt'),
        ('derived_camera_world_ty', 14, 'float', 'opt'),
        ('derived_camera_world_tz', 15, 'float', 'opt'),
        ('pixel_image_width', 16, 'uint32', 'opt'),
        ('pixel_image_height', 17, 'uint32', 'opt'),
    ],
    'SSL_BallModelStraightTwoPhase': [
        ('acc_slide', 1, 'double', 'req'),
        ('acc_roll', 2, 'double', 'req'),
        ('k_switch', 3, 'double', 'req'),
    ],
    'SSL_BallModelChipFixedLoss': [
        ('damping_xy_first_hop', 1, 'double', 'req'),
        ('damping_xy_other_hops', 2, 'double', 'req'),
        ('damping_z', 3, 'double', 'req'),
    ],
    'SSL_GeometryModels': [
        ('straight_two_phase', 1, 'SSL_BallModelStraightTwoPhase', 'opt'),
        ('chip_fixed_loss', 2, 'SSL_BallModelChipFixedLoss', 'opt'),
    ],
    'SSL_GeometryData': [
        ('field', 1, 'SSL_GeometryFieldSize', 'req'),
        ('calib', 2, 'SSL_GeometryCameraCalibration', 'rep'),
        ('models', 3, 'SSL_GeometryModels', 'opt'),
    ],
    # proto/ssl-game-controller/geom/ssl_gc_geometry.proto
    'Vector2': [('x', 1, 'float', 'req'), ('y', 2, 'float', 'req')],
    'Vector3': [('x', 1, 'float', 'req'), ('y', 2, 'float', 'req'), ('z', 3, 'float', 'req')],
    # proto/ssl-game-controller/state/ssl_gc_common.proto
    'RobotId': [('id', 1, 'uint32', 'opt'), ('team', 2, 'enum', 'opt')],
    # proto/ssl-game-controller/tracker/ssl_vision_detection_tracked.proto
    'TrackedBall': [
        ('pos', 1, 'Vector3', 'req'),
        ('vel', 2, 'Vector3', 'opt'),
        ('visibility', 3, 'float', 'opt'),
    ],
    'KickedBall': [
        ('pos', 1, 'Vector2', 'req'),
        ('vel', 2, 'Vector3', 'req'),
        ('start_timestamp', 3, 'double', 'req'),
        ('stop_timestamp', 4, 'double', 'opt'),
        ('stop_pos', 5, 'Vector2', 'opt'),
        ('robot_id', 6, 'RobotId', 'opt'),
    ],
    'TrackedRobot': [
        ('robot_id', 1, 'RobotId', 'req'),
        ('pos', 2, 'Vector2', 'req'),
        ('orientation', 3, 'float', 'req'),
        ('vel', 4, 'Vector2', 'opt'),
        ('vel_angular', 5, 'float', 'opt'),
        ('visibility', 6, 'float', 'opt'),
    ],
    'TrackedFrame': [
        ('frame_number', 1, 'uint32', 'req'),
        ('timestamp', 2, 'double', 'req'),
        ('balls', 3, 'TrackedBall', 'rep'),
        ('robots', 4, 'TrackedRobot', 'rep'),
        ('kicked_ball', 5, 'KickedBall', 'opt'),
        ('capabilities', 6, 'enum', 'rep'),  # proto2, not [packed]
    ],
    # proto/ssl-game-controller/tracker/ssl_vision_wrapper_tracked.proto
    'TrackerWrapperPacket': [
        ('uuid', 1, 'string', 'req'),
        ('source_name', 2, 'string', 'opt'),
        ('tracked_frame', 3, 'TrackedFrame', 'opt'),
    ],
    # proto/ssl-game-controller/state/ssl_gc_game_event.proto (subset used)
    'GameEvent.BallLeftField': [
        ('by_team', 1, 'enum', 'req'),
        ('by_bot', 2, 'uint32', 'opt'),
        ('location', 3, 'Vector2', 'opt'),
    ],
    'GameEvent': [
        ('ball_left_field_touch_line', 6, 'GameEvent.BallLeftField', 'opt'),  # oneof event
        ('type', 40, 'enum', 'opt'),
        ('origin', 41, 'string', 'rep'),
        ('created_timestamp', 49, 'uint64', 'opt'),
        ('id', 50, 'string', 'opt'),
    ],
    # proto/ssl-game-controller/state/ssl_gc_referee_message.proto
    'GameEventProposalGroup': [
        ('game_events', 1, 'GameEvent', 'rep'),
        ('accepted', 2, 'bool', 'opt'),
        ('id', 3, 'string', 'opt'),
    ],
    'Referee.Point': [('x', 1, 'float', 'req'), ('y', 2, 'float', 'req')],
    'Referee.TeamInfo': [
        ('name', 1, 'string', 'req'),
        ('score', 2, 'uint32', 'req'),
        ('red_cards', 3, 'uint32', 'req'),
        ('yellow_card_times', 4, 'uint32', 'packed'),
        ('yellow_cards', 5, 'uint32', 'req'),
        ('timeouts', 6, 'uint32', 'req'),
        ('timeout_time', 7, 'uint32', 'req'),
        ('goalkeeper', 8, 'uint32', 'req'),
        ('foul_counter', 9, 'uint32', 'opt'),
        ('ball_placement_failures', 10, 'uint32', 'opt'),
        ('can_place_ball', 12, 'bool', 'opt'),
        ('max_allowed_bots', 13, 'uint32', 'opt'),
        ('bot_substitution_intent', 14, 'bool', 'opt'),
        ('ball_placement_failures_reached', 15, 'bool', 'opt'),
        ('bot_substitution_allowed', 16, 'bool', 'opt'),
        ('bot_substitutions_left', 17, 'uint32', 'opt'),
        ('bot_substitution_time_left', 18, 'uint32', 'opt'),
        ('hull_color', 19, 'enum', 'opt'),
    ],
    'Referee': [
        ('packet_timestamp', 1, 'uint64', 'req'),
        ('stage', 2, 'enum', 'req'),
        ('stage_time_left', 3, 'sint64', 'opt'),
        ('command', 4, 'enum', 'req'),
        ('command_counter', 5, 'uint32', 'req'),
        ('command_timestamp', 6, 'uint64', 'req'),
        ('yellow', 7, 'Referee.TeamInfo', 'req'),
        ('blue', 8, 'Referee.TeamInfo', 'req'),
        ('designated_position', 9, 'Referee.Point', 'opt'),
        ('blue_team_on_positive_half', 10, 'bool', 'opt'),
        ('next_command', 12, 'enum', 'opt'),
        ('current_action_time_remaining', 15, 'int64', 'opt'),
        ('game_events', 16, 'GameEvent', 'rep'),
        ('game_event_proposals', 17, 'GameEventProposalGroup', 'rep'),
        ('source_identifier', 18, 'string', 'opt'),
        ('match_type', 19, 'enum', 'opt'),
        ('status_message', 20, 'string', 'opt'),
    ],
    # proto/grSim/grSim_Commands.proto, grSim_Packet.proto (RoboCup-SSL/grSim master)
    'grSim_Robot_Command': [
        ('id', 1, 'uint32', 'req'),
        ('kickspeedx', 2, 'float', 'req'),
        ('kickspeedz', 3, 'float', 'req'),
        ('veltangent', 4, 'float', 'req'),
        ('velnormal', 5, 'float', 'req'),
        ('velangular', 6, 'float', 'req'),
        ('spinner', 7, 'bool', 'req'),
        ('wheelsspeed', 8, 'bool', 'req'),
        ('wheel1', 9, 'float', 'opt'),
        ('wheel2', 10, 'float', 'opt'),
        ('wheel3', 11, 'float', 'opt'),
        ('wheel4', 12, 'float', 'opt'),
    ],
    'grSim_Commands': [
        ('timestamp', 1, 'double', 'req'),
        ('isteamyellow', 2, 'bool', 'req'),
        ('robot_commands', 3, 'grSim_Robot_Command', 'rep'),
    ],
    'grSim_Packet': [
        ('commands', 1, 'grSim_Commands', 'opt'),
        ('replacement', 2, 'grSim_Replacement', 'opt'),
    ],
    'grSim_Replacement': [],
}

VARINT_TYPES = {'uint32', 'uint64', 'int32', 'int64', 'bool', 'enum'}


def encode_scalar(number, typ, v):
    if typ in VARINT_TYPES:
        if typ == 'bool':
            v = 1 if v else 0
        return tag(number, 0) + varint(int(v))
    if typ == 'sint64':
        return tag(number, 0) + varint(zigzag64(int(v)))
    if typ == 'float':
        return tag(number, 5) + struct.pack('<f', v)
    if typ == 'double':
        return tag(number, 1) + struct.pack('<d', v)
    if typ == 'string':
        b = v.encode('utf-8')
        return tag(number, 2) + varint(len(b)) + b
    raise ValueError(typ)


def encode(msg, value):
    schema = SCHEMAS[msg]
    names = {f[0] for f in schema}
    unknown = set(value) - names
    if unknown:
        raise KeyError('%s has no field %s' % (msg, sorted(unknown)))
    out = bytearray()
    for name, number, typ, label in sorted(schema, key=lambda f: f[1]):
        if name not in value:
            if label == 'req':
                raise KeyError('%s.%s is required' % (msg, name))
            continue
        v = value[name]
        if label == 'packed':
            if v:  # an empty packed field is not written
                body = b''.join(varint(x) for x in v)
                out += tag(number, 2) + varint(len(body)) + body
            continue
        items = v if label == 'rep' else [v]
        for item in items:
            if typ in SCHEMAS:
                body = encode(typ, item)
                out += tag(number, 2) + varint(len(body)) + body
            else:
                out += encode_scalar(number, typ, item)
    return bytes(out)


def expected(msg, value):
    """value with floats rounded to what the wire carries."""
    schema = {f[0]: f for f in SCHEMAS[msg]}
    out = {}
    for name, v in value.items():
        _, _, typ, label = schema[name]
        items = v if label in ('rep', 'packed') else [v]
        conv = []
        for item in items:
            if typ in SCHEMAS:
                conv.append(expected(typ, item))
            elif typ == 'float':
                conv.append(f32(item))
            elif typ == 'double':
                conv.append(float(item))
            else:
                conv.append(item)
        out[name] = conv if label in ('rep', 'packed') else conv[0]
    return out


# ---------------------------------------------------------------------------
# Shared scenario helpers
# ---------------------------------------------------------------------------

T0 = 1752667200.0  # 2025-07-16T12:00:00Z, an arbitrary instant at RoboCup 2025
PI_F32 = f32(math.pi)  # 3.1415927410125732, which is > math.pi

# SSL_FieldShapeType (messages_robocup_ssl_geometry.proto)
SHAPE = {
    'Undefined': 0, 'CenterCircle': 1, 'TopTouchLine': 2, 'BottomTouchLine': 3,
    'LeftGoalLine': 4, 'RightGoalLine': 5, 'HalfwayLine': 6, 'CenterLine': 7,
    'LeftPenaltyStretch': 8, 'RightPenaltyStretch': 9,
    'LeftFieldLeftPenaltyStretch': 10, 'LeftFieldRightPenaltyStretch': 11,
    'RightFieldLeftPenaltyStretch': 12, 'RightFieldRightPenaltyStretch': 13,
}


def line(name, x1, y1, x2, y2, thickness, typed):
    m = {'name': name, 'p1': {'x': x1, 'y': y1}, 'p2': {'x': x2, 'y': y2},
         'thickness': thickness}
    if typed:
        m['type'] = SHAPE.get(name, 0)
    return m


def arc(name, cx, cy, r, a1, a2, thickness, typed):
    m = {'name': name, 'center': {'x': cx, 'y': cy}, 'radius': r, 'a1': a1,
         'a2': a2, 'thickness': thickness}
    if typed:
        m['type'] = SHAPE.get(name, 0)
    return m


def quat_rotate(q, v):
    """ssl-vision src/shared/util/quaternion.h rotateVectorByQuaternion."""
    x, y, z, w = q
    x2, y2, z2 = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return (
        (1.0 - 2.0 * (y2 + z2)) * v[0] + (2.0 * (xy - wz)) * v[1] + (2.0 * (xz + wy)) * v[2],
        (2.0 * (xy + wz)) * v[0] + (1.0 - 2.0 * (x2 + z2)) * v[1] + (2.0 * (yz - wx)) * v[2],
        (2.0 * (xz - wy)) * v[0] + (2.0 * (yz + wx)) * v[1] + (1.0 - 2.0 * (x2 + y2)) * v[2],
    )


def quat_invert(q):
    """quaternion.h invert(): conjugate, then divide by the squared norm."""
    x, y, z, w = -q[0], -q[1], -q[2], q[3]
    n = x * x + y * y + z * z + w * w
    return (x / n, y / n, z / n, w / n)


def sslvision_calib(cam_id, centre, q, f, ppx, ppy, dist, image=None):
    """An SSL_GeometryCameraCalibration as ssl-vision's
    CameraParameters::toProtoBuffer writes it (non-OpenCV model): q and t are
    the configured values, derived_camera_world_* = q^-1 * (-t)
    (getWorldLocation()).  t is chosen so that the camera sits at `centre`
    (world mm) and then rounded to 0.1 mm like a stored config value."""
    r = quat_rotate(q, centre)
    t = tuple(round(-c, 1) for c in r)
    world = quat_rotate(quat_invert(q), (-t[0], -t[1], -t[2]))
    m = {'camera_id': cam_id, 'focal_length': f, 'principal_point_x': ppx,
         'principal_point_y': ppy, 'distortion': dist,
         'q0': q[0], 'q1': q[1], 'q2': q[2], 'q3': q[3],
         'tx': t[0], 'ty': t[1], 'tz': t[2],
         'derived_camera_world_tx': world[0],
         'derived_camera_world_ty': world[1],
         'derived_camera_world_tz': world[2]}
    if image:
        m['pixel_image_width'], m['pixel_image_height'] = image
    return m


def pixel(cal, centre, x, y, h):
    """Approximate image position (pinhole, tilt ignored) so pixel_x/y are
    plausible for the camera that reports them; asserts the object is in the
    camera's image (2448x2048 now, 780x580 for the 2019 set-up)."""
    f = cal['focal_length']
    d = centre[2] - h
    px = round(cal['principal_point_x'] + f * (x - centre[0]) / d, 2)
    py = round(cal['principal_point_y'] - f * (y - centre[1]) / d, 2)
    w, hgt = (cal.get('pixel_image_width', 780), cal.get('pixel_image_height', 580))
    assert 0 <= px < w and 0 <= py < hgt, (cal['camera_id'], x, y, px, py)
    return px, py


# ---------------------------------------------------------------------------
# 1. ssl-vision, current master (RoboCup-SSL/ssl-vision c06bb3f8)
#    4 cameras over a Division A field, 5 m high, quadrant layout.
# ---------------------------------------------------------------------------

SV_CAM_CENTRE = {0: (-3000.0, 2250.0, 5000.0), 1: (3000.0, 2250.0, 5000.0),
                 2: (-3000.0, -2250.0, 5000.0), 3: (3000.0, -2250.0, 5000.0)}
SV_CALIB = {
    0: sslvision_calib(0, SV_CAM_CENTRE[0], (0.999962, -0.004120, 0.007310, 0.001850),
                       1748.2, 1221.37, 1030.62, 0.0612, (2448, 2048)),
    1: sslvision_calib(1, SV_CAM_CENTRE[1], (0.999947, 0.006230, -0.006540, -0.003110),
                       1751.9, 1226.84, 1019.55, 0.0587, (2448, 2048)),
    2: sslvision_calib(2, SV_CAM_CENTRE[2], (0.999971, -0.005480, -0.003950, 0.002270),
                       1746.5, 1218.90, 1027.13, 0.0633, (2448, 2048)),
    3: sslvision_calib(3, SV_CAM_CENTRE[3], (0.999958, 0.003870, 0.007990, -0.001640),
                       1753.4, 1229.61, 1022.48, 0.0601, (2448, 2048)),
}


def sslvision_field_divA_current():
    """RoboCupField::applyGeometryDivisionA + updateFieldLinesAndArcs +
    toProtoBuffer (src/shared/util/field.cpp, field_default_constants.h)."""
    L, W = 12000.0, 9000.0
    hl, hw = L / 2, W / 2
    pen_x, pen_y = hl - 1800.0, 3600.0 / 2
    t = 10.0
    lines = [
        line('TopTouchLine', -hl, hw, hl, hw, t, True),
        line('BottomTouchLine', -hl, -hw, hl, -hw, t, True),
        line('LeftGoalLine', -hl, -hw, -hl, hw, t, True),
        line('RightGoalLine', hl, -hw, hl, hw, t, True),
        line('HalfwayLine', 0.0, -hw, 0.0, hw, t, True),
        line('LeftPenaltyStretch', -pen_x, -pen_y, -pen_x, pen_y, t, True),
        line('RightPenaltyStretch', pen_x, -pen_y, pen_x, pen_y, t, True),
        line('LeftFieldLeftPenaltyStretch', -hl, -pen_y, -pen_x, -pen_y, t, True),
        line('LeftFieldRightPenaltyStretch', -hl, pen_y, -pen_x, pen_y, t, True),
        line('RightFieldRightPenaltyStretch', hl, -pen_y, pen_x, -pen_y, t, True),
        line('RightFieldLeftPenaltyStretch', hl, pen_y, pen_x, pen_y, t, True),
        line('CenterLine', -hl, 0.0, hl, 0.0, t, True),
    ]
    arcs = [arc('CenterCircle', 0.0, 0.0, 500.0, 0.0, 2.0 * math.pi, 10.0, True)]
    return {
        'field_length': 12000, 'field_width': 9000, 'goal_width': 1800,
        'goal_depth': 180, 'boundary_width': 300,
        'field_lines': lines, 'field_arcs': arcs,
        'penalty_area_depth': 1800, 'penalty_area_width': 3600,
        'center_circle_radius': 500, 'line_thickness': 10,
        'goal_center_to_penalty_mark': 8000, 'goal_height': 155,
        'ball_radius': 21.5, 'max_robot_radius': 90.0,
        'boundary_width_goal_line': 600, 'goal_substitution_area_width': 300,
    }


SSL_SOURCE_SSL_VISION = 2

sslvision_geometry = {
    'geometry': {
        'field': sslvision_field_divA_current(),
        'calib': [SV_CALIB[i] for i in range(4)],
        # RoboCupField::toProtoBuffer(SSL_GeometryModels&), defaults of
        # BallModelStraightTwoPhase / BallModelChipFixLoss in field.cpp
        'models': {
            'straight_two_phase': {'acc_slide': -3.0, 'acc_roll': -0.4, 'k_switch': 0.7},
            'chip_fixed_loss': {'damping_xy_first_hop': 0.6,
                                'damping_xy_other_hops': 0.95, 'damping_z': 0.7},
        },
    },
    'source': SSL_SOURCE_SSL_VISION,
}

# Robot heights from robocup-ssl-teams.xml: TIGERs Mannheim 143, ER-Force 150.
SV_H_YELLOW, SV_H_BLUE = 143.0, 150.0
BALL_Z_PLANE = 30.0  # plugin_detect_balls.h "Ball Z-Height" default

# Per camera: (frame_number, t_capture offset, t_sent offset, t_capture_camera,
#  balls [(conf, area, x, y)], yellow [(conf, id, x, y, orientation)], blue [...])
SV_DET = {
    0: (902341, 0.004000, 0.008213, 13862.412345,
        [(0.9312, 171, 122.3, -36.1)],
        [(0.9934, 0, -5609.6, 46.9, 0.0131), (0.9987, 1, -2477.8, 1528.4, -0.7842),
         (0.9871, 3, 382.0, 1208.7, -2.3549)],
        [(0.9952, 4, -247.7, 298.2, -0.3993)]),
    1: (902339, 0.007712, 0.011958, 13860.902117,
        [(0.9405, 168, 118.0, -34.3), (0.0862, 14, 2846.1, 2671.9)],
        [(0.9795, 3, 378.4, 1210.6, -2.3571), (0.9968, 4, 2948.1, -449.3, 1.5716)],
        [(0.9991, 0, 5538.3, -129.0, 3.0906), (0.9979, 2, 2788.0, 2611.2, -1.9024),
         (0.9903, 4, -251.6, 300.8, -0.4012)]),
    2: (902350, 0.001204, 0.005871, 13863.120044,
        [(0.9177, 176, 120.5, -32.9)],
        [(0.9958, 0, -5611.2, 50.3, 0.0118), (0.9947, 2, -1019.5, -2032.6, PI_F32)],
        [(0.9989, 3, -209.3, -1487.9, 1.2009), (0.9937, 4, -249.5, 302.1, -0.3987)]),
    3: (902344, 0.010650, 0.014402, 13861.555808,
        [(0.9268, 173, 117.7, -36.2)],
        [(0.9981, 4, 2947.5, -451.2, 1.5699)],
        [(0.9996, 0, 5537.7, -131.3, 3.0917), (0.9962, 1, 1477.6, -821.0, -PI_F32),
         (0.9975, 3, -212.3, -1491.2, 1.1994), (0.9918, 4, -252.5, 298.8, -0.4005)]),
}


def sv_ball(cam, conf, area, x, y, centre_tab=SV_CAM_CENTRE, calib_tab=SV_CALIB):
    px, py = pixel(calib_tab[cam], centre_tab[cam], x, y, BALL_Z_PLANE)
    # plugin_detect_balls.cpp: confidence, area, x, y, pixel_x, pixel_y; no z
    return {'confidence': conf, 'area': area, 'x': x, 'y': y, 'pixel_x': px, 'pixel_y': py}


def sv_robot(cam, conf, rid, x, y, orient, h, centre_tab=SV_CAM_CENTRE, calib_tab=SV_CALIB):
    px, py = pixel(calib_tab[cam], centre_tab[cam], x, y, h)
    # cmpattern_teamdetector.cpp findRobotsByModel: x, y, orientation
    # (if "Have Angles"), robot_id, pixel_x, pixel_y, height
    m = {'confidence': conf, 'x': x, 'y': y, 'pixel_x': px, 'pixel_y': py, 'height': h}
    if rid is not None:
        m['robot_id'] = rid
    if orient is not None:
        m['orientation'] = orient
    return m


def by_conf(items):
    # ssl-vision keeps robots / balls sorted by descending confidence
    return sorted(items, key=lambda m: -m['confidence'])


def sslvision_detection(cam):
    fn, dtc, dts, tcam, balls, yellow, blue = SV_DET[cam]
    frame = {
        'frame_number': fn, 't_capture': T0 + dtc, 't_sent': T0 + dts,
        'camera_id': cam,
        'balls': by_conf([sv_ball(cam, *b) for b in balls]),
        'robots_yellow': by_conf([sv_robot(cam, c, i, x, y, o, SV_H_YELLOW)
                                  for c, i, x, y, o in yellow]),
        'robots_blue': by_conf([sv_robot(cam, c, i, x, y, o, SV_H_BLUE)
                                for c, i, x, y, o in blue]),
        't_capture_camera': tcam,
    }
    return {'detection': frame, 'source': SSL_SOURCE_SSL_VISION}


def sslvision_team_marker_only():
    """Camera 1, 0.8 s later; the yellow team is configured with
    "Unique Patterns" = false, so cmpattern_teamdetector.cpp
    findRobotsByTeamMarkerOnly reports its robots with x, y, pixel and height
    but WITHOUT robot_id and WITHOUT orientation."""
    cam = 1
    frame = {
        'frame_number': 902399, 't_capture': T0 + 0.807712, 't_sent': T0 + 0.811640,
        'camera_id': cam,
        'balls': [sv_ball(cam, 0.8843, 165, 1205.4, 830.2)],
        'robots_yellow': by_conf([
            sv_robot(cam, 0.9721, None, 1650.3, 1420.8, None, SV_H_YELLOW),
            sv_robot(cam, 0.8124, None, 3312.9, -415.6, None, SV_H_YELLOW)]),
        'robots_blue': [sv_robot(cam, 0.9981, 2, 2700.4, 2500.9, -1.95, SV_H_BLUE)],
        't_capture_camera': 13861.702117,
    }
    return {'detection': frame, 'source': SSL_SOURCE_SSL_VISION}


# ---------------------------------------------------------------------------
# 2. ssl-vision as run at RoboCup 2019 (commit 50fa4e10, "Hotfixes from
#    RoboCup 2019"): 8 cameras, this instance publishing cameras 4..7.
# ---------------------------------------------------------------------------

SV19_CAM_CENTRE = {4: (-4500.0, -2250.0, 4000.0), 5: (-1500.0, -2250.0, 4000.0),
                   6: (1500.0, -2250.0, 4000.0), 7: (4500.0, -2250.0, 4000.0)}
SV19_CALIB = {
    4: sslvision_calib(4, SV19_CAM_CENTRE[4], (0.999951, -0.006020, 0.007410, 0.000930), 866.3, 391.42, 288.17, 0.1391),
    5: sslvision_calib(5, SV19_CAM_CENTRE[5], (0.999968, 0.004410, -0.006300, 0.001720), 862.9, 388.05, 293.66, 0.1354),
    6: sslvision_calib(6, SV19_CAM_CENTRE[6], (0.999940, -0.007200, -0.006930, -0.002480), 868.1, 386.77, 290.48, 0.1402),
    7: sslvision_calib(7, SV19_CAM_CENTRE[7], (0.999977, 0.003350, 0.005120, 0.002060), 864.6, 392.18, 287.31, 0.1377),
}


def sslvision_field_2019():
    """field.cpp / field_default_constants.h at 50fa4e10: Division A 2018
    constants, boundary 250, goal 1200; toProtoBuffer writes only fields 1-7;
    field lines have no `type` (added in 37903d7, 2019-10-27); penalty area
    only as lines."""
    hl, hw = 6000.0, 4500.0
    pen_x, pen_y = hl - 1200.0, 2400.0 / 2
    t = 10.0
    lines = [
        line('TopTouchLine', -hl, hw, hl, hw, t, False),
        line('BottomTouchLine', -hl, -hw, hl, -hw, t, False),
        line('LeftGoalLine', -hl, -hw, -hl, hw, t, False),
        line('RightGoalLine', hl, -hw, hl, hw, t, False),
        line('HalfwayLine', 0.0, -hw, 0.0, hw, t, False),
        line('CenterLine', -hl, 0.0, hl, 0.0, t, False),
        line('LeftPenaltyStretch', -pen_x, -pen_y, -pen_x, pen_y, t, False),
        line('RightPenaltyStretch', pen_x, -pen_y, pen_x, pen_y, t, False),
        line('LeftFieldLeftPenaltyStretch', -hl, -pen_y, -pen_x, -pen_y, t, False),
        line('LeftFieldRightPenaltyStretch', -hl, pen_y, -pen_x, pen_y, t, False),
        line('RightFieldRightPenaltyStretch', hl, -pen_y, pen_x, -pen_y, t, False),
        line('RightFieldLeftPenaltyStretch', hl, pen_y, pen_x, pen_y, t, False),
    ]
    arcs = [arc('CenterCircle', 0.0, 0.0, 500.0, 0.0, 2.0 * math.pi, 10.0, False)]
    return {'field_length': 12000, 'field_width': 9000, 'goal_width': 1200,
            'goal_depth': 180, 'boundary_width': 250,
            'field_lines': lines, 'field_arcs': arcs}


T2019 = 1562932800.0  # 2019-07-12T12:00:00Z, RoboCup 2019 Sydney

sslvision2019_geometry = {'geometry': {
    'field': sslvision_field_2019(),
    'calib': [SV19_CALIB[i] for i in (4, 5, 6, 7)],
}}


def sslvision2019_detection_cam5():
    cam = 5
    kw = dict(centre_tab=SV19_CAM_CENTRE, calib_tab=SV19_CALIB)
    frame = {
        'frame_number': 4821377, 't_capture': T2019 + 0.016411, 't_sent': T2019 + 0.019950,
        'camera_id': cam,
        'balls': [sv_ball(cam, 0.9613, 62, -820.4, -1930.7, **kw)],
        'robots_yellow': [sv_robot(cam, 0.9902, 3, -2210.5, -1405.3, 0.7731, SV_H_YELLOW, **kw)],
        'robots_blue': [sv_robot(cam, 0.9876, 1, -95.2, -2980.6, -2.9113, SV_H_BLUE, **kw)],
    }
    return {'detection': frame}  # no t_capture_camera, no wrapper source in 2019


# ---------------------------------------------------------------------------
# 3. grSim (RoboCup-SSL/grSim fe2bd291), default config, Division A,
#    default start-up formation, nobody has sent commands yet.
# ---------------------------------------------------------------------------

def grsim_sim_time(frame):
    """sslworld.cpp: step() adds last_dt to sim_time *before* sending; the
    very first step() is called with the default dt = -1 (sslworld.h), so
    frame 0 has sim_time = -1.0 and frame k has -1 + k * (1/60) (DeltaTime
    default 1.0/60, configwidget.cpp)."""
    s = -1.0
    for _ in range(frame):
        s += 1.0 / 60
    return s


# FORMATION_INSIDE_1 (sslworld.cpp RobotsFormation); SSLWorld() puts blue at
# (-x, y) and yellow at (x, y); resetRobot(): blue setDir(0), yellow setDir(180).
FORM_X = [1.50, 1.50, 1.50, 0.55, 2.50, 3.60, 3.20, 3.20, 3.20, 3.20, 3.20]
FORM_Y = [1.12, 0.0, -1.12, 0.00, 0.00, 0.00, 0.75, -0.75, 1.50, -1.50, 2.25]


def grsim_visible(cam, x, y):
    """SSLWorld::visibleInCam, CAMERA_OVERLAP = 0.2 (metres)."""
    o = 0.2
    return {0: x > -o and y > -o, 1: x > -o and y < o,
            2: x < o and y < o, 3: x < o and y > -o}[cam % 4]


def grsim_camera_position(cam):
    q = [(0.25, 0.25), (0.25, -0.25), (-0.25, -0.25), (-0.25, 0.25)][cam]
    return f32(q[0] * f32(12.0)), f32(q[1] * f32(9.0))  # QPair<float, float>


def grsim_packet(frame, cam, ball_conf, with_geometry):
    """SSLWorld::generatePacket(cam_id), noise and vanishing off (defaults)."""
    t = grsim_sim_time(frame)
    det = {'frame_number': frame, 't_capture': t, 't_sent': t, 'camera_id': cam,
           'balls': [], 'robots_yellow': [], 'robots_blue': []}
    # Ball at the centre spot, resting (z = radius): BallProjectAirborne is
    # true by default, so z is NOT set; pixel_x/y are the metres * 1000.
    if grsim_visible(cam, 0.0, 0.0):
        det['balls'].append({'confidence': ball_conf, 'x': 0.0, 'y': 0.0,
                             'pixel_x': 0.0, 'pixel_y': 0.0})
    for i in range(11):  # blue first in grSim's loop (i < Robots_Count)
        x, y = -FORM_X[i], FORM_Y[i]
        if grsim_visible(cam, x, y):
            # getDir(): y == 0 and x > 0 -> -acos(1) = -0.0 deg -> -0.0 rad
            det['robots_blue'].append({'confidence': 1.0, 'robot_id': i,
                                       'x': x * 1000.0, 'y': y * 1000.0,
                                       'orientation': -0.0,
                                       'pixel_x': x * 1000.0, 'pixel_y': y * 1000.0})
    for i in range(11):
        x, y = FORM_X[i], FORM_Y[i]
        if grsim_visible(cam, x, y):
            # setDir(180): direction (-1, +1.2e-16) -> +180 deg ->
            # normalizeAngle keeps 180 -> pi, written as float32 3.14159274
            det['robots_yellow'].append({'confidence': 1.0, 'robot_id': i,
                                         'x': x * 1000.0, 'y': y * 1000.0,
                                         'orientation': math.pi,
                                         'pixel_x': x * 1000.0, 'pixel_y': y * 1000.0})
    pkt = {'detection': det}
    if with_geometry:
        pkt['geometry'] = grsim_geometry(cam)
    return pkt


def grsim_geometry(cam):
    """generatePacket() geometry block + addFieldLinesArcs(), Division A
    defaults of configwidget.cpp.  CONVUNIT(x) = (int)(1000*x)."""
    L, W, GW, GD = 12000.0, 9000.0, 1800.0, 180.0
    R, T, PD, PW = 500.0, 10.0, 1800.0, 3600.0
    xmax = (L - 2 * T) / 2
    xmin = -xmax
    ymax = (W - T) / 2
    ymin = -ymax
    ln = lambda n, a, b, c, d: line(n, a, b, c, d, T, False)  # no `type`
    lines = [
        ln('TopTouchLine', xmin - T / 2, ymax, xmax + T / 2, ymax),
        ln('BottomTouchLine', xmin - T / 2, ymin, xmax + T / 2, ymin),
        ln('LeftGoalLine', xmin, ymin, xmin, ymax),
        ln('RightGoalLine', xmax, ymin, xmax, ymax),
        ln('HalfwayLine', 0.0, ymin, 0.0, ymax),
        ln('CenterLine', xmin, 0.0, xmax, 0.0),
        ln('LeftPenaltyStretch', xmin + PD - T / 2, -PW / 2, xmin + PD - T / 2, PW / 2),
        ln('RightPenaltyStretch', xmax - PD + T / 2, -PW / 2, xmax - PD + T / 2, PW / 2),
        ln('RightGoalTopLine', xmax, GW / 2, xmax + GD, GW / 2),
        ln('RightGoalBottomLine', xmax, -GW / 2, xmax + GD, -GW / 2),
        ln('RightGoalDepthLine', xmax + GD - T / 2, -GW / 2, xmax + GD - T / 2, GW / 2),
        ln('LeftGoalTopLine', -xmax, GW / 2, -xmax - GD, GW / 2),
        ln('LeftGoalBottomLine', -xmax, -GW / 2, -xmax - GD, -GW / 2),
        ln('LeftGoalDepthLine', -xmax - GD + T / 2, -GW / 2, -xmax - GD + T / 2, GW / 2),
        ln('LeftFieldLeftPenaltyStretch', xmin, PW / 2, xmin + PD, PW / 2),
        ln('LeftFieldRightPenaltyStretch', xmin, -PW / 2, xmin + PD, -PW / 2),
        ln('RightFieldLeftPenaltyStretch', xmax, -PW / 2, xmax - PD, -PW / 2),
        ln('RightFieldRightPenaltyStretch', xmax, PW / 2, xmax - PD, PW / 2),
    ]
    arcs = [arc('CenterCircle', 0.0, 0.0, R - T / 2, 0.0, f32(2 * math.pi), T, False)]
    cx, cy = grsim_camera_position(cam)
    calib = {'camera_id': cam, 'focal_length': 390.0, 'principal_point_x': 300.0,
             'principal_point_y': 300.0, 'distortion': 0.2,
             'q0': 0.7, 'q1': 0.7, 'q2': 0.7, 'q3': 0.7,
             'tx': 0.0, 'ty': 0.0, 'tz': 3500.0,
             'derived_camera_world_tx': float(int(1000 * cx)),
             'derived_camera_world_ty': float(int(1000 * cy)),
             'derived_camera_world_tz': 4000.0}
    return {
        'field': {'field_length': 12000, 'field_width': 9000, 'goal_width': 1800,
                  'goal_depth': 180, 'boundary_width': 300,
                  'field_lines': lines, 'field_arcs': arcs,
                  'boundary_width_goal_line': 600,
                  'goal_substitution_area_width': 300},
        'calib': [calib],  # only the calibration of this packet's camera
        'models': {
            'straight_two_phase': {'acc_slide': -14.0, 'acc_roll': -0.7, 'k_switch': 0.7},
            'chip_fixed_loss': {'damping_xy_first_hop': 0.6,
                                'damping_xy_other_hops': 0.96, 'damping_z': 0.42},
        },
    }


# ---------------------------------------------------------------------------
# 4. ER-Force simulator (robotics-erlangen/framework 9814d057), simulator-cli
#    with its defaults: geometry config/simulator/2020.txt, realism
#    config/simulator-realism/Realistic.txt.
# ---------------------------------------------------------------------------

ERF_M_TIME_NS = 1752667412345678901  # Timer::currentTime(), unix ns
ERF_VISION_DELAY_NS = 35000000       # Realistic.txt vision_delay
ERF_PROCESSING_NS = 10000000         # Realistic.txt vision_processing_time


def erforce_geometry():
    """convertToSSlGeometry (src/protobuf/geometry.cpp) of 2020.txt, float
    arithmetic as in the C++ (float * 1000.0f, then int32 for sizes)."""
    fw, fh = f32(9.02), f32(12.04)
    lw = fmul(0.01, 1000.0)
    hl = fdiv(fmul(fh, 1000.0), 2.0)
    hw = fdiv(fmul(fw, 1000.0), 2.0)
    ln = lambda n, a, b, c, d: line(n, a, b, c, d, lw, False)  # no `type`
    lines = [
        ln('TopTouchLine', -hl, hw, hl, hw),
        ln('BottomTouchLine', -hl, -hw, hl, -hw),
        ln('LeftGoalLine', -hl, -hw, -hl, hw),
        ln('RightGoalLine', hl, -hw, hl, hw),
        ln('HalfwayLine', 0.0, -hw, 0.0, hw),
        ln('CenterLine', -hl, 0.0, hl, 0.0),
    ]
    arcs = [arc('CenterCircle', 0.0, 0.0, fmul(0.5, 1000.0), 0.0, f32(2.0 * math.pi), lw, False)]
    # TYPE_2018 branch
    dd = fmul(1.8, 1000.0)
    dpos = fadd(-hl, dd)
    dwh = fdiv(fmul(3.6, 1000.0), 2.0)
    lines += [
        ln('LeftPenaltyStretch', dpos, -dwh, dpos, dwh),
        ln('RightPenaltyStretch', -dpos, -dwh, -dpos, dwh),
        ln('LeftFieldLeftPenaltyStretch', -hl, -dwh, dpos, -dwh),
        ln('LeftFieldRightPenaltyStretch', -hl, dwh, dpos, dwh),
        ln('RightFieldRightPenaltyStretch', hl, -dwh, -dpos, -dwh),
        ln('RightFieldLeftPenaltyStretch', hl, dwh, -dpos, dwh),
    ]
    field = {'field_length': int(fmul(fh, 1000.0)), 'field_width': int(fmul(fw, 1000.0)),
             'goal_width': int(fmul(1.8, 1000.0)), 'goal_depth': int(fmul(0.18, 1000.0)),
             'boundary_width': int(fmul(0.25, 1000.0)),
             'field_lines': lines, 'field_arcs': arcs}
    # Simulator::createVisionPacket: camera_position_error (Realistic: 0.1)
    v = (f32(0.3), f32(0.7), f32(0.05))
    n = f32(math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
    e = tuple(fmul(fdiv(c, n), 0.1) for c in v)
    err_x, err_y, err_z = fmul(e[1], 1000.0), fmul(-e[0], 1000.0), fmul(e[2], 1000.0)
    calib = []
    for cam_id, wx in ((0, -3010.0), (1, 3010.0)):  # 2020.txt camera_setup
        calib.append({'camera_id': cam_id, 'focal_length': 390.0,
                      'principal_point_x': 300.0, 'principal_point_y': 300.0,
                      'distortion': 0.2, 'q0': 0.7, 'q1': 0.7, 'q2': 0.7, 'q3': 0.7,
                      'tx': 0.0, 'ty': 0.0, 'tz': 3500.0,
                      'derived_camera_world_tx': fadd(wx, err_x),
                      'derived_camera_world_ty': fadd(-0.0, err_y),
                      'derived_camera_world_tz': fadd(6000.0, err_z)})
    models = {'straight_two_phase': {'acc_slide': -3.9, 'acc_roll': -0.35, 'k_switch': 0.69},
              'chip_fixed_loss': {'damping_xy_first_hop': 0.715,
                                  'damping_xy_other_hops': 1.0, 'damping_z': 0.566}}
    return {'field': field, 'calib': calib, 'models': models}


def erforce_frame(cam, balls, yellow, blue):
    """Simulator::initializeDetection + SimBall::addDetection +
    SimRobot::update: ball confidence 1, pixel 0/0, area set, no z; robot
    robot_id, confidence 1, pixel 0/0, x, y, orientation; no height."""
    return {
        'frame_number': 53417, 'camera_id': cam,
        't_capture': (ERF_M_TIME_NS + ERF_VISION_DELAY_NS - ERF_PROCESSING_NS) * 1e-9,
        't_sent': (ERF_M_TIME_NS + ERF_VISION_DELAY_NS) * 1e-9,
        'balls': [{'confidence': 1.0, 'area': a, 'x': x, 'y': y, 'pixel_x': 0.0,
                   'pixel_y': 0.0} for a, x, y in balls],
        'robots_yellow': [{'confidence': 1.0, 'robot_id': i, 'x': x, 'y': y,
                           'orientation': o, 'pixel_x': 0.0, 'pixel_y': 0.0}
                          for i, x, y, o in yellow],
        'robots_blue': [{'confidence': 1.0, 'robot_id': i, 'x': x, 'y': y,
                         'orientation': o, 'pixel_x': 0.0, 'pixel_y': 0.0}
                        for i, x, y, o in blue],
    }


# Camera 0 reports everything object_position_offset = 20 mm towards -x,
# camera 1 towards +x (positionOffsetForCamera), plus Realistic noise.
erforce_cam0 = {
    'detection': erforce_frame(
        0,
        balls=[(61, -531.1, 1034.9)],
        yellow=[(0, -5718.7, 29.2, 0.0233), (1, -1821.3, -948.6, 2.2012),
                (2, 579.1, 2101.4, -3.1391)],
        blue=[(2, -321.6, -1598.8, -1.0455)]),
    'geometry': erforce_geometry(),  # in camera 0's packet, every frame
}
erforce_cam1 = {
    'detection': erforce_frame(
        1,
        # two balls, shuffled: a dribbler mis-detection (dribbler_ball_detections)
        # next to blue 1, then the real ball
        balls=[(68, 2141.2, 431.0), (47, -491.5, 1033.1)],
        yellow=[(2, 620.8, 2099.0, -3.1402)],
        blue=[(0, 5671.2, -44.1, -3.1362), (1, 2219.6, 401.5, 3.1477),
              (2, -279.5, -1600.9, -1.0486)]),
}


# ---------------------------------------------------------------------------
# 5. TIGERs Mannheim AutoReferee / Sumatra tracker output
#    (TIGERs-Mannheim/AutoReferee 9a2394c6, TrackerPacketGenerator.generate)
# ---------------------------------------------------------------------------

TEAM_YELLOW, TEAM_BLUE = 1, 2  # ssl_gc_common.proto Team
CAP_FLYING, CAP_KICKED = 1, 3  # Capability
T_TIGERS = T0 + 200.5


def tigers_robot(rid, team, x, y, o, vx, vy, w, vis):
    return {'robot_id': {'id': rid, 'team': team}, 'pos': {'x': x, 'y': y},
            'orientation': o, 'vel': {'x': vx, 'y': vy}, 'vel_angular': w,
            'visibility': vis}


tigers_kick = {
    'uuid': '3f1c9a52-7b0e-4d8a-9f26-5c1e8b7d40a3',
    'source_name': 'TIGERs',  # VisionTrackerSender default "source-name"
    'tracked_frame': {
        'frame_number': 48213,
        'timestamp': T_TIGERS,
        'balls': [{'pos': {'x': 1.234, 'y': -0.567, 'z': 0.0},
                   'vel': {'x': 2.91, 'y': -1.05, 'z': 0.0},
                   'visibility': 0.9843}],
        'robots': [
            tigers_robot(0, TEAM_YELLOW, -5.6123, 0.0412, 0.0034, 0.01, -0.02, 0.0, 1.0),
            tigers_robot(4, TEAM_YELLOW, 0.492, -0.287, -0.3512, 0.12, -0.05, 0.31, 1.0),
            tigers_robot(7, TEAM_YELLOW, 2.1034, 1.5521, 3.1289, -0.45, 0.2, 0.05, 0.9712),
            tigers_robot(0, TEAM_BLUE, 5.548, -0.1021, 3.1402, 0.0, 0.0, 0.0, 1.0),
            tigers_robot(1, TEAM_BLUE, 3.3012, -1.225, -3.0987, -0.8, 0.3, -1.2, 1.0),
            tigers_robot(3, TEAM_BLUE, 1.002, 2.001, 1.57, 0.0, 1.1, 0.0, 0.8834),
        ],
        'kicked_ball': {'pos': {'x': 0.512, 'y': -0.312},
                        'vel': {'x': 3.5, 'y': -1.2, 'z': 0.0},
                        'start_timestamp': T_TIGERS - 0.35,
                        'stop_timestamp': T_TIGERS + 1.9,
                        'stop_pos': {'x': 3.9, 'y': -1.45},
                        'robot_id': {'id': 4, 'team': TEAM_YELLOW}},
        'capabilities': [CAP_FLYING, CAP_KICKED],
    },
}

tigers_still = {
    'uuid': '3f1c9a52-7b0e-4d8a-9f26-5c1e8b7d40a3',
    'source_name': 'TIGERs',
    'tracked_frame': {
        'frame_number': 49013,
        'timestamp': T_TIGERS + 8.0,
        # generate() always adds exactly one ball, visible or not
        'balls': [{'pos': {'x': 4.05, 'y': -1.512, 'z': 0.0},
                   'vel': {'x': 0.0, 'y': 0.0, 'z': 0.0},
                   'visibility': 0.0}],
        'robots': [
            tigers_robot(4, TEAM_YELLOW, 1.35, -0.9, -2.5, 0.0, 0.0, 0.0, 1.0),
            tigers_robot(1, TEAM_BLUE, 3.61, -1.3, PI_F32, 0.0, 0.0, 0.0, 1.0),
        ],
        'capabilities': [CAP_FLYING, CAP_KICKED],
    },
}


# ---------------------------------------------------------------------------
# 6. ssl-game-controller Referee (RoboCup-SSL/ssl-game-controller 78a9b3bb,
#    internal/app/publish/messagegenerator.go StateToRefereeMessage)
# ---------------------------------------------------------------------------

STAGE = {'NORMAL_FIRST_HALF_PRE': 0, 'NORMAL_FIRST_HALF': 1}
CMD = {'HALT': 0, 'STOP': 1, 'PREPARE_KICKOFF_YELLOW': 4, 'DIRECT_FREE_BLUE': 9}
HULL_DARK, HULL_LIGHT = 1, 2
UNKNOWN_MATCH, GROUP_PHASE = 0, 1
GE_BALL_LEFT_FIELD_TOUCH_LINE = 6
GC_SOURCE = '9c2b4e71-3d5a-4f08-b6e2-81a7c0d95f34'
T_GC_US = 1752667200000000


def team_info(name, **kw):
    """updateTeam(): every field but yellow_card_times is always written."""
    m = {'name': name, 'score': 0, 'red_cards': 0, 'yellow_cards': 0,
         'timeouts': 4, 'timeout_time': 300000000, 'goalkeeper': 0,
         'foul_counter': 0, 'ball_placement_failures': 0, 'can_place_ball': True,
         'max_allowed_bots': 11, 'bot_substitution_intent': False,
         'ball_placement_failures_reached': False, 'bot_substitution_allowed': False,
         'bot_substitutions_left': 5, 'bot_substitution_time_left': 0}
    m.update(kw)
    return m


# A fresh game controller (engine.go createInitialState, state.go NewState,
# teaminfo.go newTeamInfo, config.go DefaultControllerConfig), names untouched.
gc_initial = {
    'source_identifier': GC_SOURCE,
    'match_type': UNKNOWN_MATCH,
    'packet_timestamp': T_GC_US + 1500123,
    'stage': STAGE['NORMAL_FIRST_HALF_PRE'],
    'stage_time_left': 300000000,  # Normal.HalfTimeDuration, 5 min
    'command': CMD['HALT'],
    'command_counter': 0,
    'command_timestamp': 0,  # no command issued since start
    'yellow': team_info('Unknown', hull_color=HULL_LIGHT),
    'blue': team_info('Unknown', hull_color=HULL_DARK),
    'designated_position': {'x': 0.0, 'y': 0.0},  # PlacementPos (0, 0)
    'blue_team_on_positive_half': False,
    'next_command': CMD['PREPARE_KICKOFF_YELLOW'],  # FirstKickoffTeam YELLOW
    'current_action_time_remaining': 0,
}

# First half, yellow robot 3 kicked the ball over the touch line; the TIGERs
# AutoRef reported it (origin = its id "TIGERs AutoRef"), the engine turned it
# into a proposal (BALL_LEFT_FIELD_TOUCH_LINE behaviour ACCEPT), accepted it
# by "Engine" after the proposal timeout, and issued STOP.
T_EVENT_US = T_GC_US + 1412345678
ball_left = {'by_team': TEAM_YELLOW, 'by_bot': 3, 'location': {'x': 2.345, 'y': 4.53}}
gc_stop = {
    'source_identifier': GC_SOURCE,
    'match_type': GROUP_PHASE,
    'packet_timestamp': T_EVENT_US + 1103456,
    'stage': STAGE['NORMAL_FIRST_HALF'],
    'stage_time_left': 187654321,
    'command': CMD['STOP'],
    'command_counter': 17,
    'command_timestamp': T_EVENT_US + 1002311,
    'yellow': team_info('TIGERs Mannheim', score=1, yellow_card_times=[87500000],
                        yellow_cards=1, goalkeeper=1, foul_counter=2,
                        max_allowed_bots=10, hull_color=HULL_LIGHT),
    'blue': team_info('ER-Force', score=2, timeouts=3, timeout_time=211000000,
                      foul_counter=1, hull_color=HULL_DARK),
    # mapLocation(): placement position (m) * 1000; touch-line offset 0.2 m
    'designated_position': {'x': 2345.0, 'y': 4300.0},
    'blue_team_on_positive_half': True,
    'next_command': CMD['DIRECT_FREE_BLUE'],
    'current_action_time_remaining': -1234567,  # may be negative (proto comment)
    'game_events': [{
        'ball_left_field_touch_line': ball_left,
        'type': GE_BALL_LEFT_FIELD_TOUCH_LINE,
        'origin': ['TIGERs AutoRef', 'Engine'],  # createMergedGameEvent
        'created_timestamp': T_EVENT_US,
        'id': '5d0f3b8e-2a71-4c96-8e14-b7a93c6f2d05',  # the proposal group id
    }],
    # mapProposals(): only accepted + game_events, the group id is NOT copied
    'game_event_proposals': [{
        'game_events': [{
            'ball_left_field_touch_line': ball_left,
            'type': GE_BALL_LEFT_FIELD_TOUCH_LINE,
            'origin': ['TIGERs AutoRef'],
            'created_timestamp': T_EVENT_US,
            'id': 'a8e2c417-95d3-4b0f-a6c1-3e7d52f9b861',
        }],
        'accepted': True,
    }],
}


# ---------------------------------------------------------------------------
# 7. grSim_Packet as grSim's own sample client sends it
#    (RoboCup-SSL/grSim clients/qt/mainwindow.cpp MainWindow::sendPacket)
# ---------------------------------------------------------------------------

grsim_command = {'commands': {
    'timestamp': 0.0, 'isteamyellow': False,
    'robot_commands': [{
        'id': 3, 'kickspeedx': 0.0, 'kickspeedz': 0.0,
        'veltangent': 1.5, 'velnormal': -0.25, 'velangular': 2.0,
        'spinner': False, 'wheelsspeed': False,
        'wheel1': 0.0, 'wheel2': 0.0, 'wheel3': 0.0, 'wheel4': 0.0,
    }],
}}


FIXTURES = [
    ('ssl-vision-geometry.bin', 'SSL_WrapperPacket', sslvision_geometry),
    ('ssl-vision-detection-cam0.bin', 'SSL_WrapperPacket', sslvision_detection(0)),
    ('ssl-vision-detection-cam1.bin', 'SSL_WrapperPacket', sslvision_detection(1)),
    ('ssl-vision-detection-cam2.bin', 'SSL_WrapperPacket', sslvision_detection(2)),
    ('ssl-vision-detection-cam3.bin', 'SSL_WrapperPacket', sslvision_detection(3)),
    ('ssl-vision-detection-team-marker-only.bin', 'SSL_WrapperPacket', sslvision_team_marker_only()),
    ('ssl-vision-2019-geometry.bin', 'SSL_WrapperPacket', sslvision2019_geometry),
    ('ssl-vision-2019-detection-cam5.bin', 'SSL_WrapperPacket', sslvision2019_detection_cam5()),
    ('grsim-frame120-cam0-geometry.bin', 'SSL_WrapperPacket', grsim_packet(120, 0, 0.98401886, True)),
    ('grsim-frame121-cam2.bin', 'SSL_WrapperPacket', grsim_packet(121, 2, 0.93356234, False)),
    ('erforce-sim-cam0-geometry.bin', 'SSL_WrapperPacket', erforce_cam0),
    ('erforce-sim-cam1.bin', 'SSL_WrapperPacket', erforce_cam1),
    ('tigers-tracked-kick.bin', 'TrackerWrapperPacket', tigers_kick),
    ('tigers-tracked-ball-invisible.bin', 'TrackerWrapperPacket', tigers_still),
    ('gc-referee-initial-halt.bin', 'Referee', gc_initial),
    ('gc-referee-stop-ball-left-field.bin', 'Referee', gc_stop),
    ('grsim-packet-sample-client.bin', 'grSim_Packet', grsim_command),
]


# ---------------------------------------------------------------------------
# Schema-less wire dump (for --dump and as a well-formedness check)
# ---------------------------------------------------------------------------

def read_varint(b, i):
    shift = n = 0
    while True:
        if i >= len(b):
            raise ValueError('truncated varint')
        c = b[i]
        i += 1
        n |= (c & 0x7F) << shift
        shift += 7
        if not c & 0x80:
            return n, i
        if shift > 63:
            raise ValueError('varint too long')


def walk(b, depth=0, out=None):
    """Parses b as a message; nested length-delimited fields are parsed as
    messages when that works, else shown as bytes/strings."""
    if out is None:
        out = []
    i = 0
    while i < len(b):
        key, i = read_varint(b, i)
        f, wt = key >> 3, key & 7
        pad = '  ' * depth
        if wt == 0:
            v, i = read_varint(b, i)
            sv = v - (1 << 64) if v >> 63 else v
            out.append('%s%d: varint %d%s' % (pad, f, v, '' if sv == v else ' (=%d)' % sv))
        elif wt == 1:
            v = b[i:i + 8]
            if len(v) != 8:
                raise ValueError('truncated fixed64')
            i += 8
            out.append('%s%d: fixed64 %r' % (pad, f, struct.unpack('<d', v)[0]))
        elif wt == 5:
            v = b[i:i + 4]
            if len(v) != 4:
                raise ValueError('truncated fixed32')
            i += 4
            out.append('%s%d: fixed32 %r' % (pad, f, struct.unpack('<f', v)[0]))
        elif wt == 2:
            n, i = read_varint(b, i)
            v = b[i:i + n]
            if len(v) != n:
                raise ValueError('truncated length-delimited field')
            i += n
            sub = []
            try:
                walk(v, depth + 1, sub)
                ok = len(v) > 0
            except ValueError:
                ok = False
            try:
                text = v.decode('utf-8')
                printable = text.isprintable()
            except UnicodeDecodeError:
                printable = False
            if printable and (not ok or text.isalnum() or '-' in text or ' ' in text):
                out.append('%s%d: string %r' % (pad, f, text))
            elif ok:
                out.append('%s%d: message (%d bytes)' % (pad, f, n))
                out.extend(sub)
            else:
                out.append('%s%d: bytes %s' % (pad, f, v.hex()))
        else:
            raise ValueError('wire type %d' % wt)
    return out


def main(argv):
    if len(argv) >= 2 and argv[0] == '--dump':
        with open(argv[1], 'rb') as fh:
            print('\n'.join(walk(fh.read())))
        return 0
    check = argv[:1] == ['--check']
    exp = {}
    stale = []
    for name, msg, value in FIXTURES:
        data = encode(msg, value)
        walk(data)  # must be well-formed
        exp[name] = {'message': msg, 'bytes': len(data), 'value': expected(msg, value)}
        path = os.path.join(HERE, name)
        if check:
            with open(path, 'rb') as fh:
                if fh.read() != data:
                    stale.append(name)
        else:
            with open(path, 'wb') as fh:
                fh.write(data)
        print('%-44s %-22s %5d bytes' % (name, msg, len(data)))
    text = json.dumps(exp, indent=1, sort_keys=False) + '\n'
    path = os.path.join(HERE, 'expected.json')
    if check:
        with open(path) as fh:
            if fh.read() != text:
                stale.append('expected.json')
        if stale:
            print('STALE: ' + ', '.join(stale))
            return 1
        print('all fixtures up to date')
    else:
        with open(path, 'w') as fh:
            fh.write(text)
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
