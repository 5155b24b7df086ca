//! The heuristics of paper section 3.3 that pick, among groups of blobs that could be
//! objects, the ones that are.
//!
//! - **Minimum change**: robots and the ball move within physical limits between
//!   frames, so a candidate near where the object was last seen is more likely. The
//!   likelihood is the Gaussian kernel of equation (1),
//!   `h = 1 / (sqrt(2 pi) sigma_d) exp(-(d - mu_d)^2 / (2 sigma_d^2))`, on the
//!   displacement `d` since the object's last detection, with `mu_d` and `sigma_d`
//!   from its displacements over the last second ([`MotionHistory`]). The kernel is
//!   divided by its peak so that it lies in 0..=1 and can be summed with a
//!   probability. Displacements are kept as speeds and scaled by the time since the
//!   last detection, so a gap of a few frames does not look like a jump. The same
//!   kernel on the heading change separates the two headings a butterfly with a
//!   front dot hidden allows.
//! - **Best matching** gives each group its a-priori probability of being an object
//!   (complete pattern, one dot missing, one dot misread; entered as parameters, as
//!   in the paper), times how well the dots fit the layout.
//! - The two are **weighted and summed**; the highest sums become objects.

use std::collections::VecDeque;

use nalgebra::Point2;

/// The Gaussian kernel of equation (1) at displacement `d` for mean `mu_d` and
/// standard deviation `sigma_d` (units of `d`; the value is in their inverse).
pub fn gaussian_kernel(d: f64, mu_d: f64, sigma_d: f64) -> f64 {
    let z = (d - mu_d) / sigma_d;
    (-0.5 * z * z).exp() / ((2.0 * std::f64::consts::PI).sqrt() * sigma_d)
}

/// [`gaussian_kernel`] divided by its peak `1 / (sqrt(2 pi) sigma_d)`: 1 at
/// `d = mu_d`, falling toward 0.
pub fn relative_kernel(d: f64, mu_d: f64, sigma_d: f64) -> f64 {
    gaussian_kernel(d, mu_d, sigma_d) * (2.0 * std::f64::consts::PI).sqrt() * sigma_d
}

/// The settings of the minimum-change kernel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChangeModel {
    /// How far back detections count, ns (the paper's "last second").
    pub window_ns: u64,
    /// Floor of the displacement's standard deviation, m (a still robot's
    /// displacements are all noise).
    pub min_sigma_m: f64,
    /// Floor of the heading change's standard deviation, rad.
    pub min_turn_sigma_rad: f64,
    /// Standard deviation of the speed before there are two detections, m/s.
    pub prior_speed_sigma_m_s: f64,
    /// Likelihood of an object with no detection in the window, 0..=1.
    pub no_history_likelihood: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Seen {
    time_ns: u64,
    position: Point2<f64>,
    heading: f64,
}

/// The detections of one object over the last second.
#[derive(Clone, Debug, Default)]
pub struct MotionHistory {
    seen: VecDeque<Seen>,
}

/// Mean and standard deviation of `values` (zero for fewer than two).
fn mean_sigma(values: impl Iterator<Item = f64> + Clone) -> Option<(f64, f64)> {
    let n = values.clone().count();
    if n == 0 {
        return None;
    }
    let mean = values.clone().sum::<f64>() / n as f64;
    let variance = values.map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
    Some((mean, variance.sqrt()))
}

/// `angle` wrapped to `(-pi, pi]`.
pub fn wrap_angle(angle: f64) -> f64 {
    let wrapped = angle.rem_euclid(std::f64::consts::TAU);
    if wrapped > std::f64::consts::PI {
        wrapped - std::f64::consts::TAU
    } else {
        wrapped
    }
}

impl MotionHistory {
    /// An empty history with room for a second of detections at up to 128 Hz.
    pub fn new() -> Self {
        Self {
            seen: VecDeque::with_capacity(128),
        }
    }

    /// Records a detection at `time_ns` and forgets those older than the window.
    /// A detection older than the last one is ignored.
    pub fn record(
        &mut self,
        model: &ChangeModel,
        time_ns: u64,
        position: Point2<f64>,
        heading: f64,
    ) {
        if self.seen.back().is_some_and(|last| time_ns < last.time_ns) {
            return;
        }
        if self.seen.len() == self.seen.capacity() {
            self.seen.pop_front();
        }
        self.seen.push_back(Seen {
            time_ns,
            position,
            heading,
        });
        let horizon = time_ns.saturating_sub(model.window_ns);
        while self.seen.front().is_some_and(|s| s.time_ns < horizon) {
            self.seen.pop_front();
        }
    }

    /// Forgets everything (after a jump in time).
    pub fn clear(&mut self) {
        self.seen.clear();
    }

    /// Where and when the object was last seen, if within the window of `time_ns`.
    pub fn last(&self, model: &ChangeModel, time_ns: u64) -> Option<(u64, Point2<f64>, f64)> {
        let last = self.seen.back()?;
        let age = time_ns.checked_sub(last.time_ns)?;
        (age <= model.window_ns).then_some((last.time_ns, last.position, last.heading))
    }

    /// The minimum-change likelihood (0..=1) of the object being at `position` facing
    /// `heading` (`None`: no heading, as for the ball) at `time_ns`.
    pub fn likelihood(
        &self,
        model: &ChangeModel,
        time_ns: u64,
        position: Point2<f64>,
        heading: Option<f64>,
    ) -> f64 {
        let Some((last_ns, last_position, last_heading)) = self.last(model, time_ns) else {
            return model.no_history_likelihood;
        };
        let dt = (time_ns - last_ns) as f64 * 1e-9;
        // Speeds (m/s) and turn rates (rad/s) between consecutive detections.
        let pairs = self
            .seen
            .iter()
            .zip(self.seen.iter().skip(1))
            .filter(|(a, b)| b.time_ns > a.time_ns);
        let rate = |a: &Seen, b: &Seen| 1e9 / (b.time_ns - a.time_ns) as f64;
        let speeds = pairs
            .clone()
            .map(move |(a, b)| (b.position - a.position).norm() * rate(a, b));
        let turns = pairs.map(move |(a, b)| wrap_angle(b.heading - a.heading).abs() * rate(a, b));
        let (mean_speed, sigma_speed) =
            mean_sigma(speeds).unwrap_or((0.0, model.prior_speed_sigma_m_s));
        let mu_d = mean_speed * dt;
        let sigma_d = (sigma_speed * dt).max(model.min_sigma_m);
        let d = (position - last_position).norm();
        let mut h = relative_kernel(d, mu_d, sigma_d);
        if let Some(heading) = heading {
            let (mean_turn, sigma_turn) = mean_sigma(turns).unwrap_or((0.0, 0.0));
            let mu_turn = mean_turn * dt;
            let sigma_turn = (sigma_turn * dt).max(model.min_turn_sigma_rad);
            let turn = wrap_angle(heading - last_heading).abs();
            h *= relative_kernel(turn, mu_turn, sigma_turn);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: ChangeModel = ChangeModel {
        window_ns: 1_000_000_000,
        min_sigma_m: 0.02,
        min_turn_sigma_rad: 0.2,
        prior_speed_sigma_m_s: 3.0,
        no_history_likelihood: 0.5,
    };
    const FRAME_NS: u64 = 16_666_667;

    #[test]
    fn kernel_is_equation_one() {
        let sigma = 0.5;
        let peak = 1.0 / ((2.0 * std::f64::consts::PI).sqrt() * sigma);
        assert!((gaussian_kernel(1.0, 1.0, sigma) - peak).abs() < 1e-12);
        assert!((gaussian_kernel(1.5, 1.0, sigma) - peak * (-0.5f64).exp()).abs() < 1e-12);
        assert!((relative_kernel(0.5, 1.0, sigma) - (-0.5f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn nearer_the_expected_displacement_is_more_likely() {
        let mut history = MotionHistory::new();
        assert_eq!(history.likelihood(&MODEL, 0, Point2::origin(), None), 0.5);
        // Moving along x at 1 m/s.
        for frame in 0..30u64 {
            let x = frame as f64 * FRAME_NS as f64 * 1e-9;
            history.record(&MODEL, frame * FRAME_NS, Point2::new(x, 0.0), 0.0);
        }
        let now = 30 * FRAME_NS;
        let expected = Point2::new(30.0 * FRAME_NS as f64 * 1e-9, 0.0);
        let at = |p: Point2<f64>, heading| history.likelihood(&MODEL, now, p, Some(heading));
        assert!(at(expected, 0.0) > 0.99);
        assert!(at(expected, 0.0) > at(expected + nalgebra::Vector2::new(0.03, 0.0), 0.0));
        assert!(at(expected + nalgebra::Vector2::new(0.3, 0.0), 0.0) < 1e-6);
        // Turned by 80 degrees in one frame: not the same robot.
        assert!(at(expected, 1.4) < 1e-6);
        // Two frames later the expected displacement is twice as long.
        let later = now + 2 * FRAME_NS;
        let two = Point2::new(32.0 * FRAME_NS as f64 * 1e-9, 0.0);
        assert!(history.likelihood(&MODEL, later, two, None) > 0.99);
        // After the window, no history.
        assert_eq!(
            history.likelihood(&MODEL, now + 2_000_000_000, two, None),
            0.5
        );
    }

    #[test]
    fn history_keeps_one_second() {
        let mut history = MotionHistory::new();
        for frame in 0..200u64 {
            history.record(&MODEL, frame * FRAME_NS, Point2::origin(), 0.0);
        }
        assert!(history.seen.len() <= 61, "{}", history.seen.len());
        // Time running backwards is ignored.
        history.record(&MODEL, 0, Point2::new(5.0, 5.0), 0.0);
        assert_eq!(
            history.seen.back().map(|s| s.position),
            Some(Point2::origin())
        );
    }

    #[test]
    fn wrap_angle_is_half_open() {
        let pi = std::f64::consts::PI;
        assert!((wrap_angle(3.0 * pi) - pi).abs() < 1e-12);
        assert!((wrap_angle(-pi) - pi).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(-0.5) + 0.5).abs() < 1e-12);
    }
}
