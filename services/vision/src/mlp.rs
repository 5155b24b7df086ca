//! The colour classifier of paper section 3.1: a multilayer perceptron with three
//! inputs (hue, saturation and value, each scaled to 0..1), 20 sigmoid hidden units
//! and seven sigmoid outputs, one per [`ColorClass`], trained by back-propagation.
//!
//! A network learns the discontinuous regions a class occupies under changing light
//! from a few dozen samples, which hand-set thresholds cannot (section 3.1). It is too
//! slow to run per pixel, so it is only ever evaluated to bake a
//! [`ColorTable`](crate::ColorTable).
//!
//! Training is plain online gradient descent with momentum on the squared error, the
//! samples shuffled every epoch. Everything random comes from one seeded PCG stream,
//! so one seed and one sample list give the same network bit for bit.

use color_samples::{ColorClass, Sample};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::color::Hsv;

/// Inputs: hue, saturation, value.
pub const INPUTS: usize = 3;
/// Hidden units (section 3.1: "the best accuracy was found to be around 20").
pub const HIDDEN: usize = 20;
/// Outputs: one per colour class.
pub const OUTPUTS: usize = ColorClass::COUNT;

/// How to train (the `[vision.training]`-style settings of a calibration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// Seeds the initial weights and the order of the samples.
    pub seed: u64,
    /// Passes over the samples.
    pub epochs: u32,
    /// Step size of gradient descent.
    pub learning_rate: f64,
    /// Fraction of the previous step added to each step, 0..1 (0 is plain SGD).
    pub momentum: f64,
    /// Initial weights are uniform in `-initial_weight..initial_weight`.
    pub initial_weight: f64,
    /// Stops early once an epoch's mean squared error is at most this (0: never).
    pub target_error: f64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            epochs: 4000,
            learning_rate: 0.1,
            momentum: 0.9,
            initial_weight: 2.0,
            target_error: 0.0,
        }
    }
}

/// Why a network could not be trained.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TrainError {
    /// There is nothing to learn from.
    #[error("no training samples")]
    NoSamples,
    /// A setting is out of range.
    #[error("training setting {name} = {value} is outside {range}")]
    Setting {
        /// The setting.
        name: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        range: &'static str,
    },
}

impl TrainConfig {
    /// Checks every setting; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), TrainError> {
        let checks = [
            (
                "learning_rate",
                self.learning_rate,
                self.learning_rate > 0.0 && self.learning_rate <= 10.0,
                "(0, 10]",
            ),
            (
                "momentum",
                self.momentum,
                (0.0..1.0).contains(&self.momentum),
                "[0, 1)",
            ),
            (
                "initial_weight",
                self.initial_weight,
                self.initial_weight > 0.0 && self.initial_weight <= 10.0,
                "(0, 10]",
            ),
            (
                "target_error",
                self.target_error,
                (0.0..=1.0).contains(&self.target_error),
                "[0, 1]",
            ),
        ];
        for (name, value, ok, range) in checks {
            if !ok {
                return Err(TrainError::Setting { name, value, range });
            }
        }
        Ok(())
    }
}

/// Weights of one layer: a row per unit, the last column its bias.
type Layer<const IN: usize, const OUT: usize> = [[f64; IN]; OUT];

/// The 3-20-7 sigmoid network.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    /// Input to hidden, `[w_h, w_s, w_v, bias]` per hidden unit.
    hidden: Layer<{ INPUTS + 1 }, HIDDEN>,
    /// Hidden to output, 20 weights and a bias per output.
    output: Layer<{ HIDDEN + 1 }, OUTPUTS>,
}

/// One gradient step with momentum on a layer: unit `u`'s weight from input `i`
/// (the bias after the last input, whose input is 1) moves by
/// `rate * delta[u] * input[i] + momentum * previous step`.
fn update<const IN: usize>(
    weights: &mut [[f64; IN]],
    steps: &mut [[f64; IN]],
    deltas: &[f64],
    inputs: &[f64],
    rate: f64,
    momentum: f64,
) {
    for ((unit, unit_steps), delta) in weights.iter_mut().zip(steps.iter_mut()).zip(deltas) {
        for (i, (weight, step)) in unit.iter_mut().zip(unit_steps.iter_mut()).enumerate() {
            let input = inputs.get(i).copied().unwrap_or(1.0);
            let change = rate * delta * input + momentum * *step;
            *step = change;
            *weight += change;
        }
    }
}

fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

impl Mlp {
    /// A network with weights uniform in `-scale..scale` drawn from `seed`.
    pub fn random(seed: u64, scale: f64) -> Self {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let mut weight = || scale * (2.0 * rng.random::<f64>() - 1.0);
        Self {
            hidden: std::array::from_fn(|_| std::array::from_fn(|_| weight())),
            output: std::array::from_fn(|_| std::array::from_fn(|_| weight())),
        }
    }

    /// Trains a network on `samples` by back-propagation (section 3.1), calling
    /// `progress(epoch, error)` after every epoch with that epoch's mean squared
    /// error (over samples and outputs, targets 1 for the sample's class and 0 for
    /// the others).
    pub fn train(
        samples: &[Sample],
        config: &TrainConfig,
        mut progress: impl FnMut(u32, f64),
    ) -> Result<Self, TrainError> {
        config.validate()?;
        if samples.is_empty() {
            return Err(TrainError::NoSamples);
        }
        let mut network = Self::random(config.seed, config.initial_weight);
        // The shuffle has its own stream so the weights do not depend on the epochs.
        let mut rng = Pcg64Mcg::seed_from_u64(config.seed ^ 0x5eed_5a3b_1e5a_3b1e);
        let data: Vec<([f64; INPUTS], usize)> = samples
            .iter()
            .map(|s| {
                (
                    Hsv::from_rgb(s.rgb).normalized(),
                    usize::from(s.class.index()),
                )
            })
            .collect();
        let mut order: Vec<usize> = (0..data.len()).collect();
        let mut step = Self {
            hidden: [[0.0; INPUTS + 1]; HIDDEN],
            output: [[0.0; HIDDEN + 1]; OUTPUTS],
        };
        for epoch in 1..=config.epochs {
            for i in (1..order.len()).rev() {
                order.swap(i, rng.random_range(0..=i));
            }
            let mut squared = 0.0;
            for &index in &order {
                let (inputs, class) = data[index];
                squared += network.learn(&inputs, class, config, &mut step);
            }
            let error = squared / (data.len() * OUTPUTS) as f64;
            progress(epoch, error);
            if error <= config.target_error {
                break;
            }
        }
        Ok(network)
    }

    /// One back-propagation step toward `class` for `inputs`; returns the squared
    /// error before the step.
    fn learn(
        &mut self,
        inputs: &[f64; INPUTS],
        class: usize,
        config: &TrainConfig,
        step: &mut Self,
    ) -> f64 {
        let hidden = self.hidden_activations(inputs);
        let outputs = self.output_sums(&hidden).map(sigmoid);
        let mut squared = 0.0;
        let mut output_delta = [0.0; OUTPUTS];
        for (k, delta) in output_delta.iter_mut().enumerate() {
            let error = f64::from(u8::from(k == class)) - outputs[k];
            squared += error * error;
            *delta = error * outputs[k] * (1.0 - outputs[k]);
        }
        let mut hidden_delta = [0.0; HIDDEN];
        for (j, delta) in hidden_delta.iter_mut().enumerate() {
            let back: f64 = (0..OUTPUTS)
                .map(|k| output_delta[k] * self.output[k][j])
                .sum();
            *delta = back * hidden[j] * (1.0 - hidden[j]);
        }
        let (rate, momentum) = (config.learning_rate, config.momentum);
        update(
            &mut self.output,
            &mut step.output,
            &output_delta,
            &hidden,
            rate,
            momentum,
        );
        update(
            &mut self.hidden,
            &mut step.hidden,
            &hidden_delta,
            inputs,
            rate,
            momentum,
        );
        squared
    }

    fn hidden_activations(&self, inputs: &[f64; INPUTS]) -> [f64; HIDDEN] {
        self.hidden.map(|[wh, ws, wv, bias]| {
            sigmoid(wh * inputs[0] + ws * inputs[1] + wv * inputs[2] + bias)
        })
    }

    /// Output units before their sigmoid (which keeps the order, so the class is
    /// the largest of these).
    fn output_sums(&self, hidden: &[f64; HIDDEN]) -> [f64; OUTPUTS] {
        self.output.map(|weights| {
            let mut sum = weights[HIDDEN];
            for (w, h) in weights.iter().zip(hidden) {
                sum += w * h;
            }
            sum
        })
    }

    /// The seven outputs, 0..1 each, in class order.
    pub fn outputs(&self, hsv: Hsv) -> [f64; OUTPUTS] {
        let hidden = self.hidden_activations(&hsv.normalized());
        self.output_sums(&hidden).map(sigmoid)
    }

    /// The class with the largest output (the first of equal ones).
    pub fn classify(&self, hsv: Hsv) -> ColorClass {
        let sums = self.output_sums(&self.hidden_activations(&hsv.normalized()));
        let mut best = 0;
        for (k, &sum) in sums.iter().enumerate() {
            if sum > sums[best] {
                best = k;
            }
        }
        ColorClass::ALL[best]
    }

    /// Fraction of `samples` classified as labelled (0 for none).
    pub fn accuracy(&self, samples: &[Sample]) -> f64 {
        if samples.is_empty() {
            return 0.0;
        }
        let right = samples
            .iter()
            .filter(|s| self.classify(Hsv::from_rgb(s.rgb)) == s.class)
            .count();
        right as f64 / samples.len() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Clusters of the six colours the renderer uses and a few backgrounds, with
    /// a little spread.
    fn clusters() -> Vec<Sample> {
        let centres = [
            ([235, 102, 15], ColorClass::Orange),
            ([219, 199, 31], ColorClass::Yellow),
            ([28, 69, 199], ColorClass::Blue),
            ([38, 204, 71], ColorClass::Green),
            ([232, 79, 158], ColorClass::Pink),
            ([51, 107, 56], ColorClass::Background),
            ([18, 18, 20], ColorClass::Background),
            ([209, 214, 209], ColorClass::Background),
        ];
        let mut samples = Vec::new();
        for (rgb, class) in centres {
            for scale in [0.6, 0.8, 1.0] {
                samples.push(Sample {
                    rgb: rgb.map(|c: u8| (f64::from(c) * scale) as u8),
                    class,
                });
            }
        }
        samples
    }

    #[test]
    fn learns_separated_clusters() {
        let samples = clusters();
        let mut errors = Vec::new();
        let network = Mlp::train(&samples, &TrainConfig::default(), |epoch, error| {
            errors.push((epoch, error));
        })
        .expect("trains");
        assert_eq!(errors.len(), TrainConfig::default().epochs as usize);
        let (first, last) = (errors[0].1, errors[errors.len() - 1].1);
        assert!(last < first / 10.0, "error {first} -> {last}");
        assert_eq!(network.accuracy(&samples), 1.0);
        let outputs = network.outputs(Hsv::from_rgb(samples[0].rgb));
        assert!(outputs.iter().all(|o| (0.0..=1.0).contains(o)));
    }

    #[test]
    fn one_seed_gives_one_network() {
        let samples = clusters();
        let config = TrainConfig {
            epochs: 50,
            ..TrainConfig::default()
        };
        let train = |config: &TrainConfig| Mlp::train(&samples, config, |_, _| {}).expect("trains");
        assert_eq!(train(&config), train(&config));
        let other = TrainConfig {
            seed: 2,
            ..config.clone()
        };
        assert_ne!(train(&config), train(&other));
    }

    #[test]
    fn stops_at_the_target_error() {
        let config = TrainConfig {
            target_error: 0.05,
            ..TrainConfig::default()
        };
        let mut epochs = 0;
        Mlp::train(&clusters(), &config, |epoch, _| epochs = epoch).expect("trains");
        assert!(epochs < config.epochs, "{epochs}");
    }

    #[test]
    fn bad_settings_and_no_samples_are_named() {
        let config = TrainConfig::default();
        assert_eq!(
            Mlp::train(&[], &config, |_, _| {}),
            Err(TrainError::NoSamples)
        );
        let bad = TrainConfig {
            momentum: 1.0,
            ..config
        };
        let error = Mlp::train(&clusters(), &bad, |_, _| {}).expect_err("bad momentum");
        assert!(error.to_string().contains("momentum = 1"), "{error}");
        let nan = TrainConfig {
            learning_rate: f64::NAN,
            ..TrainConfig::default()
        };
        assert!(nan.validate().is_err());
    }
}
