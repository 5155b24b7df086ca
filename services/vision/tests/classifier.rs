//! The colour classifier on simulator images (paper sections 3.1 and 7.1): trained on
//! 35 samples at 1000 lux and 35 at 600 lux, it must classify held-out samples from
//! other matches at those levels and at levels it never saw, and its tables must
//! answer exactly as it does.

mod common;

use common::{Match, network, paper_samples, table};
use sim::calibration::sample_frame;
use vision::{ColorClass, ColorTable, Hsv, Mlp, Sample, TableKind, TrainConfig};

/// Every labelled sample of match `seed` after `seconds`, seen at `lux`.
fn held_out(seed: u64, seconds: f64, lux: f64) -> Vec<Sample> {
    let mut game = Match::new(seed);
    game.play((seconds * common::RATE_HZ) as usize);
    let renderer = game.renderer(lux, seed);
    let frame = game.render(&renderer, 7);
    let points = game.labelled_points(40, 20, seed);
    sample_frame(&frame, &game.camera, &points).expect("valid frame")
}

fn confusion(mlp: &Mlp, samples: &[Sample]) -> String {
    let mut wrong = Vec::new();
    for s in samples {
        let got = mlp.classify(Hsv::from_rgb(s.rgb));
        if got != s.class {
            wrong.push(format!("{:?} {} as {}", s.rgb, s.class, got));
        }
    }
    wrong.join("; ")
}

#[test]
fn protocol_has_seventy_samples() {
    let samples = paper_samples();
    assert_eq!(samples.len(), 70);
    for class in ColorClass::ALL {
        let count = samples.iter().filter(|s| s.class == class).count();
        let expected = match class {
            ColorClass::Cyan => 0,
            ColorClass::Background => 20,
            _ => 10,
        };
        assert_eq!(count, expected, "{class}");
    }
}

#[test]
fn network_learns_its_samples() {
    let accuracy = network().accuracy(paper_samples());
    assert_eq!(accuracy, 1.0, "{}", confusion(network(), paper_samples()));
}

/// Stated accuracy: at least 98 % at the two calibration levels and at 800, 1300
/// and 1600 lux, which training never saw; at least 95 % at 400 lux, a third below
/// the darkest calibration level, where the robots' black tops are darker than any
/// sample.
#[test]
fn held_out_accuracy_across_luminance() {
    let mlp = network();
    let mut report = Vec::new();
    let levels = [
        (201, 2.0, 1000.0, 0.98),
        (202, 20.0, 600.0, 0.98),
        (203, 1.5, 800.0, 0.98),
        (204, 22.0, 1300.0, 0.98),
        (205, 24.0, 1600.0, 0.98),
        (206, 26.0, 400.0, 0.95),
    ];
    for (seed, seconds, lux, required) in levels {
        let samples = held_out(seed, seconds, lux);
        assert!(samples.len() > 120, "{} samples", samples.len());
        let accuracy = mlp.accuracy(&samples);
        report.push(format!(
            "{lux} lux: {:.1} % of {}",
            accuracy * 100.0,
            samples.len()
        ));
        assert!(
            accuracy >= required,
            "{lux} lux: {accuracy}: {}",
            confusion(mlp, &samples)
        );
    }
    println!("held-out accuracy: {}", report.join(", "));
}

#[test]
fn tables_answer_as_the_network_at_bin_centres() {
    let mlp = network();
    let samples = held_out(207, 21.0, 900.0);
    for kind in [TableKind::Rgb, TableKind::Hsv] {
        let table = table(kind);
        for sample in &samples {
            let expected = mlp.classify(ColorTable::bin_center(kind, sample.rgb));
            assert_eq!(table.classify(sample.rgb), expected, "{kind} {sample:?}");
        }
        // Quantisation costs little accuracy.
        let agree = samples
            .iter()
            .filter(|s| table.classify(s.rgb) == mlp.classify(Hsv::from_rgb(s.rgb)))
            .count();
        assert!(
            agree * 100 >= samples.len() * 98,
            "{kind}: {agree} of {}",
            samples.len()
        );
    }
}

#[test]
fn training_reports_a_falling_error_and_is_reproducible() {
    let mut errors = Vec::new();
    let config = TrainConfig {
        epochs: 300,
        ..TrainConfig::default()
    };
    let a = Mlp::train(paper_samples(), &config, |epoch, error| {
        errors.push((epoch, error))
    })
    .expect("trains");
    let b = Mlp::train(paper_samples(), &config, |_, _| {}).expect("trains");
    assert_eq!(a, b);
    assert_eq!(errors.len(), 300);
    assert_eq!(errors[0].0, 1);
    assert!(
        errors[299].1 < errors[0].1 / 2.0,
        "{:?} -> {:?}",
        errors[0],
        errors[299]
    );
}
