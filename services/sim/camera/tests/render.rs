//! Golden pixels: expected values are worked out by hand from the crate docs' formulas
//! and albedo table, and pixels are found through `CameraModel::project`.

use field::camera::CameraModel;
use field::{Field, FieldConfig};
use ipc_types::{CameraFrame, TeamColor};
use nalgebra::{Point2, Point3, Rotation2, Vector2, Vector3};
use patterns::{DotColor, PatternTable};
use robot_model::RobotModel;
use sim_camera::{RenderSettings, Renderer, Scene, SceneBall, SceneRobot};

// 255 x albedo at 1000 lux, rounded.
const CARPET: [u8; 3] = [51, 107, 56];
const LINE: [u8; 3] = [209, 214, 209];
const ROBOT: [u8; 3] = [18, 18, 20];
const YELLOW: [u8; 3] = [219, 199, 31];
const BLUE: [u8; 3] = [28, 69, 199];
const GREEN: [u8; 3] = [38, 204, 71];
const PINK: [u8; 3] = [232, 79, 158];
const BALL: [u8; 3] = [235, 102, 15];

/// Height of the robots' tops, m.
const TOP: f64 = 0.15;

fn field() -> Field {
    FieldConfig::default().field()
}

fn camera(width: u32, height: u32) -> CameraModel {
    CameraModel::layout(&field(), 1, width, height, 4.0)[0].clone()
}

/// Even lighting, no noise.
fn clean() -> RenderSettings {
    RenderSettings {
        noise_sigma: 0.0,
        uneven_lighting: 0.0,
        ..RenderSettings::default()
    }
}

fn renderer(camera: &CameraModel, settings: &RenderSettings) -> Renderer {
    Renderer::new(
        &field(),
        camera,
        &RobotModel::default(),
        &PatternTable::paper(),
        settings,
    )
    .expect("valid settings")
}

fn render(renderer: &Renderer, scene: &Scene, frame_index: u64) -> Box<CameraFrame> {
    let mut frame = bytemuck::zeroed_box::<CameraFrame>();
    renderer.render(scene, frame_index, &mut frame);
    frame
}

fn robot(team: TeamColor, id: u32, (x, y): (f64, f64), heading_deg: f64) -> SceneRobot {
    SceneRobot {
        team,
        id,
        position: Point2::new(x, y),
        heading: heading_deg.to_radians(),
        velocity: Vector2::zeros(),
        angular_velocity: 0.0,
    }
}

/// The pixel showing field point `(x, y)` at height `z`.
fn pixel(frame: &CameraFrame, camera: &CameraModel, (x, y): (f64, f64), z: f64) -> [u8; 3] {
    let image = camera.project(Point3::new(x, y, z)).expect("visible");
    let (u, v) = (image.x.floor() as usize, image.y.floor() as usize);
    let i = v * frame.stride_bytes as usize + 3 * u;
    [frame.pixels[i], frame.pixels[i + 1], frame.pixels[i + 2]]
}

/// A point given in `robot`'s frame (mm), on the field.
fn on_robot(robot: &SceneRobot, [x_mm, y_mm]: [f64; 2]) -> (f64, f64) {
    let point = robot.position + Rotation2::new(robot.heading) * Vector2::new(x_mm, y_mm) / 1000.0;
    (point.x, point.y)
}

fn assert_near(actual: [u8; 3], expected: [u8; 3], what: &str) {
    let close = actual
        .iter()
        .zip(&expected)
        .all(|(&a, &e)| a.abs_diff(e) <= 1);
    assert!(close, "{what}: {actual:?}, expected {expected:?}");
}

fn dot_value(color: DotColor) -> [u8; 3] {
    match color {
        DotColor::Green => GREEN,
        DotColor::Pink => PINK,
    }
}

#[test]
fn golden_pixels() {
    let camera = camera(1280, 1024);
    let renderer = renderer(&camera, &clean());
    let table = PatternTable::paper();
    let robots = vec![
        robot(TeamColor::Yellow, 0, (1.0, 0.5), 30.0),
        robot(TeamColor::Blue, 11, (-2.0, -1.2), -100.0),
    ];
    let scene = Scene {
        robots: robots.clone(),
        ball: Some(SceneBall {
            position: Point3::new(0.3, -0.4, 0.0215),
            velocity: Vector3::zeros(),
        }),
    };
    let frame = render(&renderer, &scene, 0);
    assert_eq!(
        (frame.width, frame.height, frame.stride_bytes),
        (1280, 1024, 3840)
    );

    for robot in &robots {
        let team = if robot.team == TeamColor::Yellow {
            YELLOW
        } else {
            BLUE
        };
        let at = |mm| pixel(&frame, &camera, on_robot(robot, mm), TOP);
        assert_near(at([0.0, 0.0]), team, "centre dot");
        let colors = table.colors(robot.id).expect("in the table");
        for (dot, (&center, &color)) in table.layout().dots_mm.iter().zip(&colors).enumerate() {
            assert_near(
                at(center),
                dot_value(color),
                &format!("dot {dot} of {}", robot.id),
            );
        }
        // Behind the centre dot between the rear dots, and beside it.
        assert_near(at([-75.0, 0.0]), ROBOT, "top behind the centre");
        assert_near(at([0.0, 45.0]), ROBOT, "top left of the centre");
    }
    assert_near(pixel(&frame, &camera, (0.3, -0.4), 0.0215), BALL, "ball");
    assert_near(pixel(&frame, &camera, (2.0, 1.5), 0.0), CARPET, "carpet");
    // The centre circle where it crosses the image axes falls mid-pixel and covers it.
    assert_near(
        pixel(&frame, &camera, (-0.5, 0.0), 0.0),
        LINE,
        "centre circle",
    );
    assert_near(
        pixel(&frame, &camera, (0.0, 0.5), 0.0),
        LINE,
        "centre circle",
    );
}

#[test]
fn line_edges_are_anti_aliased() {
    let camera = camera(1280, 1024);
    let frame = render(&renderer(&camera, &clean()), &Scene::default(), 0);
    // The touch line y = 3 m at x = 2 m (column 886). The focal length is
    // 1280 * 4 / 10.4 = 492.31 px, so 123.08 px/m on the carpet: the line's centre is at
    // v = 512 - 369.23 = 142.77 and its 10 mm span 1.23 px, [142.15, 143.38]. Row 142
    // is c = 84.6 % line, row 143 38.5 %; the value is
    // 255 (0.20 + 0.62 c, 0.42 + 0.42 c, 0.22 + 0.60 c).
    let at = |row: usize| {
        let i = row * 3840 + 3 * 886;
        [frame.pixels[i], frame.pixels[i + 1], frame.pixels[i + 2]]
    };
    assert_near(at(142), [185, 198, 186], "row 142");
    assert_near(at(143), [112, 148, 115], "row 143");
    assert_near(at(141), CARPET, "row 141");
    assert_near(at(144), CARPET, "row 144");
}

#[test]
fn luminance_follows_the_model() {
    let camera = camera(1280, 1024);
    let carpet = (2.0, 1.5);
    let line = (-0.5, 0.0);
    let at_lux = |lux: f64| {
        let frame = render(
            &renderer(
                &camera,
                &RenderSettings {
                    luminance_lux: lux,
                    ..clean()
                },
            ),
            &Scene::default(),
            0,
        );
        (
            pixel(&frame, &camera, carpet, 0.0),
            pixel(&frame, &camera, line, 0.0),
        )
    };
    // B(500) = 0.5^0.8 = 0.57435, S = (1.075, 1, 0.925):
    // carpet 255 (0.20, 0.42, 0.22) B S = (31.49, 61.51, 29.80),
    // line 255 (0.82, 0.84, 0.82) B S = (129.10, 123.03, 111.09).
    let (carpet_500, line_500) = at_lux(500.0);
    assert_near(carpet_500, [31, 62, 30], "carpet at 500 lux");
    assert_near(line_500, [129, 123, 111], "line at 500 lux");
    // Warmer: the white line turns red over blue.
    assert!(line_500[0] > line_500[2] + 15);
    // B(1500) = 1.38316, S = (0.925, 1, 1.075): carpet (65.25, 148.14, 83.42); the
    // line saturates.
    let (carpet_1500, line_1500) = at_lux(1500.0);
    assert_near(carpet_1500, [65, 148, 83], "carpet at 1500 lux");
    assert_eq!(line_1500, [255, 255, 255]);
    // Cooler: blue gains on red.
    let ratio = |v: [u8; 3]| f64::from(v[2]) / f64::from(v[0]);
    assert!(ratio(carpet_1500) > ratio(CARPET) + 0.1 && ratio(CARPET) > ratio(carpet_500) + 0.1);

    // Changing the lux level re-renders the background.
    let mut renderer = renderer(&camera, &clean());
    renderer.set_luminance(500.0);
    let frame = render(&renderer, &Scene::default(), 0);
    assert_near(
        pixel(&frame, &camera, carpet, 0.0),
        [31, 62, 30],
        "after set_luminance",
    );
    assert_eq!(renderer.settings().luminance_lux, 500.0);
    // And objects follow: yellow at 500 lux, 255 (0.86, 0.78, 0.12) B S = (135.4, 114.2, 16.3).
    let yellow = robot(TeamColor::Yellow, 1, (1.0, 1.0), 0.0);
    let frame = render(
        &renderer,
        &Scene {
            robots: vec![yellow],
            ball: None,
        },
        0,
    );
    assert_near(
        pixel(&frame, &camera, (1.0, 1.0), TOP),
        [135, 114, 16],
        "yellow at 500 lux",
    );
}

#[test]
fn noise_has_the_configured_spread_and_is_reproducible() {
    let camera = camera(1280, 1024);
    let noisy = RenderSettings {
        noise_sigma: 3.0,
        seed: 11,
        ..clean()
    };
    let scene = Scene {
        robots: vec![robot(TeamColor::Blue, 2, (-1.0, 1.0), 45.0)],
        ball: None,
    };
    let frame = render(&renderer(&camera, &noisy), &scene, 7);
    // Carpet between x = 1 and 3 m, y = 0.5 and 2.5 m: no lines, nothing drawn.
    let (top_left, bottom_right) = (
        camera.project(Point3::new(1.0, 2.5, 0.0)).expect("visible"),
        camera.project(Point3::new(3.0, 0.5, 0.0)).expect("visible"),
    );
    let mut differences = Vec::new();
    for v in top_left.y as usize..bottom_right.y as usize {
        for u in top_left.x as usize..bottom_right.x as usize {
            for (c, &carpet) in CARPET.iter().enumerate() {
                let value = frame.pixels[v * 3840 + 3 * u + c];
                differences.push(f64::from(value) - f64::from(carpet));
            }
        }
    }
    let n = differences.len() as f64;
    assert!(n > 150_000.0);
    let mean = differences.iter().sum::<f64>() / n;
    let sigma = (differences.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!(mean.abs() < 0.1, "mean {mean}");
    assert!((sigma - 3.0).abs() < 0.15, "std-dev {sigma}");

    // The same seed and frame reproduce the bytes, from a renderer built afresh.
    let again = render(&renderer(&camera, &noisy), &scene, 7);
    assert!(frame.pixels[..] == again.pixels[..]);
    let next = render(&renderer(&camera, &noisy), &scene, 8);
    assert!(frame.pixels[..] != next.pixels[..]);
    let reseeded = render(
        &renderer(&camera, &RenderSettings { seed: 12, ..noisy }),
        &scene,
        7,
    );
    assert!(frame.pixels[..] != reseeded.pixels[..]);
}

#[test]
fn heading_turns_the_dots() {
    let camera = camera(1280, 1024);
    let renderer = renderer(&camera, &clean());
    // Paper id 0: front-right pink, the others green.
    let turned = robot(TeamColor::Yellow, 0, (-1.0, 1.5), 90.0);
    let frame = render(
        &renderer,
        &Scene {
            robots: vec![turned],
            ball: None,
        },
        0,
    );
    // Front-right (32.5, -56.29) mm turned by 90° is (56.29, 32.5) mm: +x and a bit +y.
    let (sin60, cos60) = (60f64.to_radians().sin(), 0.5);
    let front_right = (-1.0 + 0.065 * sin60, 1.5 + 0.065 * cos60);
    let front_left = (-1.0 - 0.065 * sin60, 1.5 + 0.065 * cos60);
    assert_near(
        pixel(&frame, &camera, front_right, TOP),
        PINK,
        "front-right",
    );
    assert_near(pixel(&frame, &camera, front_left, TOP), GREEN, "front-left");
    // Where the front-right dot would be unturned lies the back-right dot now.
    let unturned = (-1.0 + 0.065 * cos60, 1.5 - 0.065 * sin60);
    assert_near(pixel(&frame, &camera, unturned, TOP), GREEN, "back-right");
}

#[test]
fn tops_are_cut_flat_in_front_and_seen_in_perspective() {
    let camera = camera(1280, 1024);
    let renderer = renderer(&camera, &clean());
    let ahead = robot(TeamColor::Blue, 4, (0.0, 1.0), 0.0);
    // Near a corner: 4.72 m off axis, so the top shows 22.6 px further out than the foot.
    let corner = robot(TeamColor::Yellow, 5, (4.0, 2.5), 0.0);
    // Paper id 12 does not exist: not drawn.
    let unknown = robot(TeamColor::Yellow, 12, (-2.5, 2.0), 0.0);
    let frame = render(
        &renderer,
        &Scene {
            robots: vec![ahead, corner, unknown],
            ball: None,
        },
        0,
    );
    // 78 mm ahead lies inside the round hull but beyond the flat front at 65 mm.
    assert_near(
        pixel(&frame, &camera, (0.078, 1.0), TOP),
        CARPET,
        "beyond the front",
    );
    assert_near(
        pixel(&frame, &camera, (-0.078, 1.0), TOP),
        ROBOT,
        "as far behind",
    );
    assert_near(
        pixel(&frame, &camera, (4.0, 2.5), TOP),
        YELLOW,
        "corner robot's centre dot",
    );
    assert_near(
        pixel(&frame, &camera, (4.0, 2.5), 0.0),
        ROBOT,
        "corner robot's side",
    );
    let foot = camera.project(Point3::new(4.0, 2.5, 0.0)).expect("visible");
    let top = camera.project(Point3::new(4.0, 2.5, TOP)).expect("visible");
    assert!((top - foot).norm() > 20.0);
    assert_near(
        pixel(&frame, &camera, (-2.5, 2.0), TOP),
        CARPET,
        "robot without a pattern",
    );
}

#[test]
fn motion_blur_smears_but_keeps_what_is_drawn() {
    let camera = camera(1280, 1024);
    let mut fast = robot(TeamColor::Yellow, 3, (1.5, 1.5), 0.0);
    fast.velocity = Vector2::new(3.0, 0.0);
    fast.angular_velocity = 8.0;
    let still = robot(TeamColor::Yellow, 3, (1.5, 1.5), 0.0);
    let blurred = RenderSettings {
        motion_blur: true,
        ..clean()
    };
    let scene = |robot: &SceneRobot| Scene {
        robots: vec![robot.clone()],
        ball: None,
    };
    let sharp = render(&renderer(&camera, &clean()), &scene(&still), 0);
    let ignored = render(&renderer(&camera, &clean()), &scene(&fast), 0);
    assert!(
        sharp.pixels[..] == ignored.pixels[..],
        "velocity matters only with blur"
    );
    let smeared = render(&renderer(&camera, &blurred), &scene(&fast), 0);
    // Around the robot: pixels change, and the sums stay (blur moves colour, it does
    // not make it).
    let center = camera.project(Point3::new(1.5, 1.5, TOP)).expect("visible");
    let (mut changed, mut sharp_sums, mut smeared_sums) = (0, [0i64; 3], [0i64; 3]);
    for v in center.y as usize - 32..center.y as usize + 32 {
        for u in center.x as usize - 32..center.x as usize + 32 {
            let i = v * 3840 + 3 * u;
            let (before, after) = (&sharp.pixels[i..i + 3], &smeared.pixels[i..i + 3]);
            for (c, (&before, &after)) in before.iter().zip(after).enumerate() {
                changed += usize::from(before != after);
                sharp_sums[c] += i64::from(before);
                smeared_sums[c] += i64::from(after);
            }
        }
    }
    assert!(changed > 100, "{changed} values changed");
    for (c, (sharp, smeared)) in sharp_sums.iter().zip(smeared_sums).enumerate() {
        let drift = (sharp - smeared).abs() as f64 / *sharp as f64;
        assert!(drift < 0.01, "channel {c} drifts {drift}");
    }
}

#[test]
fn uneven_lighting_is_smooth_and_bounded() {
    let camera = camera(1280, 1024);
    let uneven = RenderSettings {
        uneven_lighting: 1.0,
        seed: 5,
        ..clean()
    };
    let frame = render(&renderer(&camera, &uneven), &Scene::default(), 0);
    let green = |u: usize, v: usize| i32::from(frame.pixels[v * 3840 + 3 * u + 1]);
    let seen = |x: f64, y: f64| camera.project(Point3::new(x, y, 0.0)).expect("visible");
    let (mut low, mut high) = (i32::MAX, i32::MIN);
    // Carpet from y = 1.1 to 2.9 m either side of the halfway line, inside the goal lines.
    for (x0, x1) in [(-4.4, -0.1), (0.1, 4.4)] {
        let (start, end) = (seen(x0, 2.9), seen(x1, 1.1));
        for v in (start.y as usize..end.y as usize).step_by(5) {
            for u in start.x as usize..end.x as usize {
                low = low.min(green(u, v));
                high = high.max(green(u, v));
                let step = (green(u, v) - green(u + 1, v)).abs();
                assert!(step <= 1, "{step} levels at ({u}, {v})");
            }
        }
    }
    // G = 1 + (0.4 H - 0.5 rho^2) spans at least the vignetting's 0.5 somewhere.
    assert!(high - low > 20, "{low}..{high}");
    assert!(low as f64 >= 107.1 * 0.5 - 1.0, "{low}");
}

#[test]
fn other_frame_sizes_and_cameras() {
    let small = camera(640, 512);
    let renderer = renderer(&small, &clean());
    let yellow = robot(TeamColor::Yellow, 6, (-1.2, 0.8), 0.0);
    let mut frame = bytemuck::zeroed_box::<CameraFrame>();
    frame.pixels.fill(0xab);
    renderer.render(
        &Scene {
            robots: vec![yellow],
            ball: None,
        },
        3,
        &mut frame,
    );
    assert_eq!(frame.validate(), Ok(()));
    assert_eq!(
        (
            frame.camera_id,
            frame.width,
            frame.height,
            frame.stride_bytes
        ),
        (0, 640, 512, 1920)
    );
    assert_near(
        pixel(&frame, &small, (-1.2, 0.8), TOP),
        YELLOW,
        "centre dot at 640 x 512",
    );
    assert_near(
        pixel(&frame, &small, (2.0, 1.5), 0.0),
        CARPET,
        "carpet at 640 x 512",
    );
    // Every image byte is written; what lies beyond the image is left alone.
    let scene = Scene {
        robots: vec![robot(TeamColor::Yellow, 6, (-1.2, 0.8), 0.0)],
        ball: None,
    };
    let clean_frame = render(&renderer, &scene, 3);
    assert!(frame.pixels[..640 * 512 * 3] == clean_frame.pixels[..640 * 512 * 3]);
    assert!(frame.pixels[640 * 512 * 3..].iter().all(|&b| b == 0xab));

    // The second of two cameras turned by 90°, over Division A.
    let field_a = FieldConfig {
        division: field::Division::A,
        ..FieldConfig::default()
    }
    .field();
    let right = CameraModel::layout(&field_a, 2, 1280, 1024, 4.0)[1].clone();
    let renderer = Renderer::new(
        &field_a,
        &right,
        &RobotModel::default(),
        &PatternTable::standard(),
        &clean(),
    )
    .expect("valid");
    // Facing away from the camera's axis, so that its side shows behind it.
    let blue = robot(TeamColor::Blue, 15, (3.0, -2.0), -95.0);
    let frame = render(
        &renderer,
        &Scene {
            robots: vec![blue.clone()],
            ball: None,
        },
        0,
    );
    assert_eq!(frame.camera_id, 1);
    assert_near(pixel(&frame, &right, (3.0, -2.0), TOP), BLUE, "centre dot");
    for &center in &PatternTable::standard().layout().dots_mm {
        assert_near(
            pixel(&frame, &right, on_robot(&blue, center), TOP),
            PINK,
            "id 15 dot",
        );
    }
    assert_near(
        pixel(&frame, &right, on_robot(&blue, [78.0, 0.0]), TOP),
        CARPET,
        "beyond front",
    );
}

#[test]
fn bad_settings_and_sizes_are_refused() {
    let bad = RenderSettings {
        noise_sigma: -1.0,
        ..RenderSettings::default()
    };
    let error = Renderer::new(
        &field(),
        &camera(1280, 1024),
        &RobotModel::default(),
        &PatternTable::paper(),
        &bad,
    )
    .expect_err("negative noise");
    assert!(error.contains("noise_sigma"), "{error}");
    let nan = RenderSettings {
        luminance_lux: f64::NAN,
        ..RenderSettings::default()
    };
    assert!(nan.validate().is_err());
    let huge = camera(2048, 1024);
    let error = Renderer::new(
        &field(),
        &huge,
        &RobotModel::default(),
        &PatternTable::paper(),
        &clean(),
    )
    .expect_err("too wide");
    assert!(error.contains("2048"), "{error}");
}

#[test]
fn settings_read_with_defaults_and_refuse_unknown_keys() {
    use serde::Deserialize;
    use serde::de::value::{Error, MapDeserializer};
    let read = |entries: Vec<(&'static str, f64)>| {
        RenderSettings::deserialize(MapDeserializer::<_, Error>::new(entries.into_iter()))
    };
    let settings = read(vec![("luminance_lux", 600.0)]).expect("known key");
    assert_eq!(
        settings,
        RenderSettings {
            luminance_lux: 600.0,
            ..RenderSettings::default()
        }
    );
    assert_eq!(RenderSettings::default().noise_sigma, 3.0);
    assert!(read(vec![("lux", 600.0)]).is_err());
}
