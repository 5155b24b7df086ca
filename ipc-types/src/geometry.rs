use bytemuck::{Pod, Zeroable};
use iceoryx2::prelude::ZeroCopySend;

use crate::{FrameHeader, assert_size, impl_frame};

/// Cameras a geometry frame can describe.
pub const MAX_CAMERAS: usize = 8;

/// Field dimensions, as in the league's `SSL_GeometryFieldSize` but in metres.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct FieldSize {
    /// Length of the playing area between the goal lines.
    pub field_length: f32,
    /// Width of the playing area between the touch lines.
    pub field_width: f32,
    /// Inner width of a goal.
    pub goal_width: f32,
    /// Inner depth of a goal.
    pub goal_depth: f32,
    /// Height of a goal.
    pub goal_height: f32,
    /// Distance from the field lines to the boundary wall.
    pub boundary_width: f32,
    /// Depth of a defense area, from the goal line into the field.
    pub defense_area_depth: f32,
    /// Width of a defense area, along the goal line.
    pub defense_area_width: f32,
    /// Radius of the centre circle.
    pub center_circle_radius: f32,
    /// Width of the field lines.
    pub line_thickness: f32,
    /// Distance from a goal's centre to its penalty mark.
    pub goal_center_to_penalty_mark: f32,
    /// Radius of the ball.
    pub ball_radius: f32,
    /// Radius of the largest robot.
    pub max_robot_radius: f32,
    /// Robots a team fields in this division.
    pub robots_per_team: u32,
}

/// One camera's calibration, as in `SSL_GeometryCameraCalibration` but in metres.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable, ZeroCopySend)]
pub struct CameraCalibration {
    /// Camera id.
    pub camera_id: u32,
    /// Focal length in pixels.
    pub focal_length_px: f32,
    /// Principal point in pixels.
    pub principal_point_px: [f32; 2],
    /// Radial distortion coefficient.
    pub distortion: f32,
    /// Rotation quaternion (q0..q3, as on the wire).
    pub rotation: [f32; 4],
    /// Translation (tx, ty, tz, as on the wire).
    pub translation: [f32; 3],
    /// Camera position in the field frame.
    pub position: [f32; 3],
    /// Image width in pixels.
    pub image_width: u32,
    /// Image height in pixels.
    pub image_height: u32,
}

/// The league's two-phase straight and fixed-loss chip ball models
/// (`SSL_BallModelStraightTwoPhase`, `SSL_BallModelChipFixedLoss`), in doubles as on
/// the wire.
///
/// This is the one description of how a ball moves: the built-in world's physical ball
/// starts from it (`[sim.ball.motion]`), the model our side assumes where the venue
/// publishes none is one (`[field.ball]`), and a venue's geometry carries one.
/// [`BallModel::default`] is the league's typical ball, [`BallModel::LEAGUE`].
#[repr(C)]
#[derive(
    Clone, Copy, Debug, PartialEq, Pod, Zeroable, ZeroCopySend, serde::Serialize, serde::Deserialize,
)]
#[serde(default, deny_unknown_fields)]
pub struct BallModel {
    /// Deceleration while sliding (negative), m/s^2.
    pub acc_slide: f64,
    /// Deceleration while rolling (negative), m/s^2.
    pub acc_roll: f64,
    /// Fraction of the kick speed at which sliding turns into rolling.
    pub k_switch: f64,
    /// Horizontal speed kept after the first bounce of a chip.
    pub chip_damping_xy_first_hop: f64,
    /// Horizontal speed kept after later bounces.
    pub chip_damping_xy_other_hops: f64,
    /// Vertical speed kept after a bounce.
    pub chip_damping_z: f64,
}

impl BallModel {
    /// The league's typical ball on today's carpets: slides at -3.6 m/s² until it keeps
    /// 69 % of its kick speed, then rolls at -0.35 m/s²; a chip keeps 75 % of its
    /// horizontal speed at the first bounce, 95 % at later ones, 55 % of its vertical.
    pub const LEAGUE: Self = Self {
        acc_slide: -3.6,
        acc_roll: -0.35,
        k_switch: 0.69,
        chip_damping_xy_first_hop: 0.75,
        chip_damping_xy_other_hops: 0.95,
        chip_damping_z: 0.55,
    };
}

impl Default for BallModel {
    /// [`BallModel::LEAGUE`], never zeros.
    fn default() -> Self {
        Self::LEAGUE
    }
}

/// Field, cameras and ball model: what every stage needs to know about the venue.
/// Field-fixed. Published with history, so a stage that starts late still gets it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable, ZeroCopySend)]
pub struct GeometryFrame {
    /// Common header.
    pub header: FrameHeader,
    /// Field dimensions.
    pub field: FieldSize,
    /// Ball motion models, where `has_ball_model` says the venue gave them.
    pub ball_model: BallModel,
    /// Number of valid entries in `cameras`.
    pub camera_count: u32,
    /// Nonzero when `ball_model` is the venue's (geometry may carry none: then every
    /// stage uses the model our side assumes, `[field.ball]`).
    pub has_ball_model: u32,
    /// Camera calibrations.
    pub cameras: [CameraCalibration; MAX_CAMERAS],
}
assert_size!(GeometryFrame, 688);
impl_frame!(GeometryFrame);

impl GeometryFrame {
    /// The venue's ball model, if the geometry carries one.
    pub fn ball_model(&self) -> Option<&BallModel> {
        (self.has_ball_model != 0).then_some(&self.ball_model)
    }

    /// Sets the venue's ball model.
    pub fn set_ball_model(&mut self, model: &BallModel) {
        self.ball_model = *model;
        self.has_ball_model = 1;
    }
}
