//! Bad input is an error that names what is wrong, never a panic: frames with
//! impossible layouts or from unknown cameras, damaged table files, bad settings.

use field::FieldConfig;
use field::camera::CameraModel;
use ipc_types::{CameraFrame, DetectionFrame};
use patterns::PatternTable;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use robot_model::RobotModel;
use vision::{
    BlobDetector, ColorClass, ColorTable, SetupError, TableKind, Vision, VisionConfig, VisionError,
};

fn table() -> ColorTable {
    ColorTable::bake_with(TableKind::Rgb, |hsv| {
        if hsv.s > 0.7 && hsv.v > 0.5 {
            ColorClass::Pink
        } else {
            ColorClass::Background
        }
    })
}

fn setup(width: u32, height: u32) -> (Vision, CameraModel) {
    let field = FieldConfig::default().field();
    let camera = CameraModel::layout(&field, 1, width, height, 4.0)[0].clone();
    let vision = Vision::new(
        &VisionConfig::default(),
        table(),
        vec![camera.clone()],
        PatternTable::paper(),
        &RobotModel::default(),
        &field,
    )
    .expect("valid setup");
    (vision, camera)
}

fn frame(width: u32, height: u32) -> Box<CameraFrame> {
    let mut frame = bytemuck::zeroed_box::<CameraFrame>();
    frame.set_rgb8_layout(width, height);
    frame
}

fn error_of(vision: &mut Vision, frame: &CameraFrame) -> String {
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    out.ball_count = 5;
    let error = vision.process(frame, 0, &mut out).expect_err("bad frame");
    assert_eq!(out.ball_count + out.yellow_count + out.blue_count, 0);
    error.to_string()
}

#[test]
fn bad_frames_are_named() {
    let (mut vision, _) = setup(640, 480);
    let mut good = frame(640, 480);
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    vision.process(&good, 0, &mut out).expect("valid frame");

    let zero = frame(0, 480);
    assert!(error_of(&mut vision, &zero).contains("zero width or height"));
    let huge = frame(1281, 480);
    assert!(error_of(&mut vision, &huge).contains("1281x480 exceeds 1280x1024"));
    let mut narrow = frame(640, 480);
    narrow.stride_bytes = 100;
    assert!(error_of(&mut vision, &narrow).contains("stride 100 is below the 1920 bytes"));
    let mut wide = frame(640, 480);
    wide.stride_bytes = 20_000;
    assert!(error_of(&mut vision, &wide).contains("stride 20000 overflows"));
    let mut format = frame(640, 480);
    format.pixel_format = 3;
    assert!(error_of(&mut vision, &format).contains("unknown pixel format 3"));
    good.camera_id = 4;
    let unknown = error_of(&mut vision, &good);
    assert!(
        unknown.contains("camera id 4 is not configured (configured: [0])"),
        "{unknown}"
    );
    let other_size = frame(320, 240);
    let mismatch = error_of(&mut vision, &other_size);
    assert!(
        mismatch.contains("320 x 240 image, but its model is for 640 x 480"),
        "{mismatch}"
    );
}

#[test]
fn padded_rows_are_read_through_the_stride() {
    let (mut vision, _) = setup(64, 48);
    let mut padded = frame(64, 48);
    padded.stride_bytes = 64 * 3 + 16;
    // A pink square at (10..14, 20..24), written through the stride.
    for y in 20..24 {
        for x in 10..14 {
            let o = y * padded.stride_bytes as usize + 3 * x;
            padded.pixels[o..o + 3].copy_from_slice(&[255, 20, 150]);
        }
    }
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    vision.process(&padded, 0, &mut out).expect("valid frame");
    let blobs = vision.blobs();
    assert_eq!(blobs.len(), 1);
    assert_eq!(blobs[0].area_px, 16);
    assert_eq!(
        (blobs[0].centroid_px.x, blobs[0].centroid_px.y),
        (12.0, 22.0)
    );
}

#[test]
fn random_frame_headers_never_panic() {
    let (mut vision, _) = setup(640, 480);
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let mut frame = frame(640, 480);
    let mut out: DetectionFrame = bytemuck::Zeroable::zeroed();
    for _ in 0..2000 {
        frame.width = rng.random_range(0..2000);
        frame.height = rng.random_range(0..2000);
        frame.stride_bytes = rng.random_range(0..8000);
        frame.pixel_format = rng.random_range(0..2);
        frame.camera_id = rng.random_range(0..2);
        let _ = vision.process(&frame, rng.random(), &mut out);
    }
    let mut frame = self::frame(640, 480);
    for byte in frame.pixels[..640 * 480 * 3].iter_mut() {
        *byte = rng.random();
    }
    vision
        .process(&frame, 1, &mut out)
        .expect("noise is a valid image");
}

#[test]
fn damaged_table_files_are_named() {
    let good = table().to_bytes();
    let dir = std::env::temp_dir().join(format!("vision-bad-input-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty", Vec::new(), "truncated: 0 bytes, 28 needed"),
        (
            "truncated",
            good[..1000].to_vec(),
            "truncated: 1000 bytes, 262172 needed",
        ),
        (
            "long",
            [good.as_slice(), &[0; 3]].concat(),
            "3 bytes after its payload",
        ),
        (
            "text",
            b"# not a table\n".repeat(4),
            "does not start with \"SSLVCTAB\"",
        ),
        (
            "flipped",
            {
                let mut b = good.clone();
                b[100_000] ^= 0x40;
                b
            },
            "checksum mismatch",
        ),
        (
            "wrong size",
            {
                let mut b = good.clone();
                b[14] = 65;
                b
            },
            "dimensions [64, 65, 64]",
        ),
    ];
    for (name, bytes, message) in cases {
        let error = ColorTable::from_bytes(&bytes).expect_err(name).to_string();
        assert!(error.contains(message), "{name}: {error}");
        let path = dir.join(name);
        std::fs::write(&path, &bytes).expect("writes");
        let config = VisionConfig {
            color_table: Some(path.clone()),
            ..VisionConfig::default()
        };
        let error = config.load_table().expect_err(name).to_string();
        assert!(error.contains(message), "{name}: {error}");
    }
    // The wrong kind for the configuration.
    let path = dir.join("rgb.table");
    table().write(&path).expect("writes");
    let hsv = VisionConfig {
        color_table: Some(path.clone()),
        table_kind: TableKind::Hsv,
        ..VisionConfig::default()
    };
    let error = hsv.load_table().expect_err("wrong kind").to_string();
    assert!(error.contains("kind rgb, but hsv was asked for"), "{error}");
    let rgb = VisionConfig {
        color_table: Some(path),
        ..VisionConfig::default()
    };
    assert_eq!(rgb.load_table().expect("loads"), Some(table()));
    assert_eq!(VisionConfig::default().load_table().expect("no file"), None);
    // Garbage of every length never panics.
    let mut rng = Pcg64Mcg::seed_from_u64(4);
    for len in (0..200).chain([262_171, 262_172, 262_173]) {
        let mut bytes: Vec<u8> = (0..len).map(|_| rng.random()).collect();
        if len > 8 {
            bytes[..8].copy_from_slice(b"SSLVCTAB");
        }
        assert!(ColorTable::from_bytes(&bytes).is_err());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_label_images_are_named() {
    let mut detector = BlobDetector::new();
    let error = detector
        .segment_labels(&[ColorClass::Green; 5], 2, 3, 1)
        .expect_err("short")
        .to_string();
    assert!(error.contains("2 x 3 needs 6 labels, got 5"), "{error}");
    let error = detector
        .segment_labels(&[], 0, 3, 1)
        .expect_err("empty")
        .to_string();
    assert!(error.contains("0 x 3"), "{error}");
    assert!(matches!(
        vision::reference::flood_fill_blobs(&[], 70_000, 1, 1),
        Err(VisionError::LabelImageSize { .. })
    ));
}

#[test]
fn settings_are_checked() {
    let parsed: VisionConfig = toml::from_str(
        "min_blob_area_px = 6\ntable_kind = \"hsv\"\ncolor_table = \"/tmp/t.table\"\n",
    )
    .expect("valid section");
    assert_eq!(parsed.min_blob_area_px, 6);
    assert_eq!(parsed.table_kind, TableKind::Hsv);
    assert_eq!(
        parsed.ring_tolerance_mm,
        VisionConfig::default().ring_tolerance_mm
    );
    let unknown = toml::from_str::<VisionConfig>("min_blob_area = 6\n").expect_err("typo");
    assert!(unknown.to_string().contains("min_blob_area"), "{unknown}");
    let kind = toml::from_str::<VisionConfig>("table_kind = \"yuv\"\n").expect_err("kind");
    assert!(kind.to_string().contains("yuv"), "{kind}");

    let field = FieldConfig::default().field();
    let camera = CameraModel::layout(&field, 1, 640, 480, 4.0)[0].clone();
    let build = |config: &VisionConfig, cameras: Vec<CameraModel>| {
        Vision::new(
            config,
            table(),
            cameras,
            PatternTable::paper(),
            &RobotModel::default(),
            &field,
        )
        .map(|_| ())
    };
    let bad = VisionConfig {
        missing_dot_probability: 1.5,
        ..VisionConfig::default()
    };
    let error = build(&bad, vec![camera.clone()]).expect_err("bad probability");
    assert_eq!(
        error.to_string(),
        "vision.missing_dot_probability = 1.5 is outside [0, 1]"
    );
    let nan = VisionConfig {
        ring_tolerance_mm: f64::NAN,
        ..VisionConfig::default()
    };
    assert!(build(&nan, vec![camera.clone()]).is_err());
    let config = VisionConfig::default();
    assert_eq!(build(&config, vec![]), Err(SetupError::NoCameras));
    assert_eq!(
        build(&config, vec![camera.clone(), camera.clone()]),
        Err(SetupError::DuplicateCamera(0))
    );
    let low = CameraModel {
        position: [0.0, 0.0, 0.1],
        ..camera
    };
    let error = build(&config, vec![low]).expect_err("too low").to_string();
    assert!(error.contains("camera 0 at 0.1 m is not above"), "{error}");
}
