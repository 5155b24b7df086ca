//! Butterfly patterns from blobs (paper section 3.3): around each team-colour blob,
//! the green and pink dot blobs at the ring distance; the rotated layout fitted to
//! them gives the heading and tells which dot is which, and the dots' colours give
//! the id through the shared [`PatternTable`].
//!
//! Everything here is in the plane of the robots' tops, in field millimetres: blob
//! centroids are unprojected at the robot height first, so the layout's distances
//! and angles hold anywhere in the image.
//!
//! With four dots, each of the four ways of laying the dots (sorted by angle around
//! the centre) onto the layout's slots (front-right, front-left, back-left,
//! back-right, counter-clockwise) is fitted by least squares (rotation and
//! translation, the centre dot included); the best fit is the one that puts the
//! widely spaced pair at the front and the narrow pair at the rear. Its rotation is
//! the heading and its translation the robot's centre.
//!
//! Groups that do not read as a complete pattern still become candidates, for the
//! [heuristics](crate::heuristics) to weigh (the paper's best matching): three dots
//! that fit the layout with one slot empty give one candidate per colour the missing
//! dot could have (and per layout they fit: hiding a front dot leaves three dots that
//! fit two headings 80° apart); four dots whose colours name no id give the ids one
//! misread dot away.

use nalgebra::{Point2, Rotation2, Vector2};
use patterns::{DotColor, PatternTable};

use crate::heuristics::wrap_angle;

/// How a candidate's dots matched the pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MatchKind {
    /// Four dots in the layout whose colours name the id.
    Complete,
    /// Three dots in the layout; the dot of this slot was not seen and is taken to
    /// have the colour the id needs.
    MissingDot {
        /// The empty slot (0 front-right, 1 front-left, 2 back-left, 3 back-right).
        slot: usize,
    },
    /// Four dots in the layout whose colours name no id; this slot's colour is taken
    /// to be misread.
    MisreadDot {
        /// The slot whose colour is flipped.
        slot: usize,
    },
}

/// A group of blobs that may be one robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// The robot id the group would be.
    pub id: u32,
    /// Centre of the fitted layout, field m.
    pub position: Point2<f64>,
    /// Heading of the fitted layout, counter-clockwise from +x, rad in `(-pi, pi]`.
    pub heading: f64,
    /// How the dots matched.
    pub kind: MatchKind,
    /// Root-mean-square distance of the blobs from the fitted layout, mm.
    pub fit_error_mm: f64,
    /// A-priori probability of the kind times the quality of the fit, 0..=1.
    pub probability: f64,
    /// Index of the team blob among the centres given.
    pub center: usize,
    /// Index of the dot blob in each slot, among the dots given.
    pub dots: [Option<usize>; 4],
}

/// Tolerances and a-priori probabilities of the matching.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MatchParams {
    /// How far a dot's distance from the centre may differ from the ring's, mm.
    pub ring_tolerance_mm: f64,
    /// Standard deviation `s` of the fit-quality factor `exp(-e^2 / (2 s^2))` on the
    /// fit error `e`, mm.
    pub fit_sigma_mm: f64,
    /// Largest fit error of a pattern, mm.
    pub max_fit_error_mm: f64,
    /// A-priori probability that a complete pattern is its robot.
    pub complete: f64,
    /// A-priori probability that three fitting dots are a robot with a given colour
    /// of the missing dot.
    pub missing_dot: f64,
    /// A-priori probability that four fitting dots with one misread colour are a
    /// robot.
    pub misread_dot: f64,
}

/// At most this many dots around one centre are tried (the nearest to the ring).
const MAX_NEAR_DOTS: usize = 6;

/// Finds pattern candidates around team-colour blobs.
#[derive(Clone, Debug)]
pub struct ButterflyDetector {
    table: PatternTable,
    params: MatchParams,
    /// Dots near the current centre: (ring error mm, dot index).
    near: Vec<(f64, usize)>,
    /// The same dots: (angle around the centre, dot index).
    by_angle: Vec<(f64, usize)>,
}

/// The best rigid fit of a layout to blobs.
#[derive(Clone, Copy, Debug)]
struct Fit {
    heading: f64,
    center_mm: Vector2<f64>,
    error_mm: f64,
}

/// Least-squares rotation and translation taking `model` points (robot frame, mm)
/// onto `data` points (field, mm), and the root-mean-square residual.
fn fit(model: &[Vector2<f64>], data: &[Vector2<f64>]) -> Fit {
    let n = model.len().max(1) as f64;
    let model_mean = model.iter().sum::<Vector2<f64>>() / n;
    let data_mean = data.iter().sum::<Vector2<f64>>() / n;
    let (mut dot, mut cross) = (0.0, 0.0);
    for (m, d) in model.iter().zip(data) {
        let (m, d) = (m - model_mean, d - data_mean);
        dot += m.dot(&d);
        cross += m.perp(&d);
    }
    let heading = cross.atan2(dot);
    let rotation = Rotation2::new(heading);
    let center_mm = data_mean - rotation * model_mean;
    let squared: f64 = model
        .iter()
        .zip(data)
        .map(|(m, d)| (rotation * m + center_mm - d).norm_squared())
        .sum();
    Fit {
        heading,
        center_mm,
        error_mm: (squared / n).sqrt(),
    }
}

impl ButterflyDetector {
    /// A detector for robots wearing `table`'s patterns.
    pub fn new(table: PatternTable, params: MatchParams) -> Self {
        Self {
            table,
            params,
            near: Vec::with_capacity(16),
            by_angle: Vec::with_capacity(16),
        }
    }

    /// The pattern table in use.
    pub fn table(&self) -> &PatternTable {
        &self.table
    }

    fn slot_model(&self, slot: usize) -> Vector2<f64> {
        let [x, y] = self
            .table
            .layout()
            .dots_mm
            .get(slot)
            .copied()
            .unwrap_or_default();
        Vector2::new(x, y)
    }

    /// Appends to `out` the candidates around each of `centers` (team-colour blobs,
    /// field m at the robots' top) formed with `dots` (identification dot blobs,
    /// field m, and their colours).
    pub fn candidates(
        &mut self,
        centers: &[Point2<f64>],
        dots: &[(Point2<f64>, DotColor)],
        out: &mut Vec<Candidate>,
    ) {
        let ring_mm = patterns::DotLayout::RING_RADIUS_MM;
        for (center_index, center) in centers.iter().enumerate() {
            self.near.clear();
            for (i, (dot, _)) in dots.iter().enumerate() {
                let error = ((dot - center).norm() * 1000.0 - ring_mm).abs();
                if error <= self.params.ring_tolerance_mm {
                    self.near.push((error, i));
                }
            }
            if self.near.len() < 3 {
                continue;
            }
            self.near.sort_by(|a, b| a.0.total_cmp(&b.0));
            self.near.truncate(MAX_NEAR_DOTS);
            let center_mm = center.coords * 1000.0;
            let mut by_angle = std::mem::take(&mut self.by_angle);
            by_angle.clear();
            by_angle.extend(self.near.iter().map(|&(_, i)| {
                let offset = dots[i].0.coords * 1000.0 - center_mm;
                (offset.y.atan2(offset.x), i)
            }));
            by_angle.sort_by(|a, b| a.0.total_cmp(&b.0));
            let before = out.len();
            self.four_dot_candidates(center_index, center_mm, &by_angle, dots, out);
            if out.len() == before {
                self.three_dot_candidates(center_index, center_mm, &by_angle, dots, out);
            }
            self.by_angle = by_angle;
        }
    }

    /// Fits `slots` (slot of each chosen dot) to the dots `chosen` and the centre.
    fn fit_slots(
        &self,
        center_mm: Vector2<f64>,
        chosen: &[usize],
        slots: &[usize],
        dots: &[(Point2<f64>, DotColor)],
    ) -> Fit {
        let mut model = [Vector2::zeros(); 5];
        let mut data = [center_mm; 5];
        for (k, (&dot, &slot)) in chosen.iter().zip(slots).enumerate() {
            model[k + 1] = self.slot_model(slot);
            data[k + 1] = dots[dot].0.coords * 1000.0;
        }
        let n = chosen.len() + 1;
        fit(&model[..n], &data[..n])
    }

    fn quality(&self, error_mm: f64) -> f64 {
        let s = self.params.fit_sigma_mm;
        (-0.5 * (error_mm / s) * (error_mm / s)).exp()
    }

    fn four_dot_candidates(
        &self,
        center: usize,
        center_mm: Vector2<f64>,
        near: &[(f64, usize)],
        dots: &[(Point2<f64>, DotColor)],
        out: &mut Vec<Candidate>,
    ) {
        let n = near.len();
        let mut best: Option<(Fit, [usize; 4])> = None;
        for a in 0..n {
            for b in a + 1..n {
                for c in b + 1..n {
                    for d in c + 1..n {
                        // Already in angle order: only the starting slot varies.
                        let chosen = [near[a].1, near[b].1, near[c].1, near[d].1];
                        for first in 0..4 {
                            let slots = [0, 1, 2, 3].map(|k| (k + 4 - first) % 4);
                            let fit = self.fit_slots(center_mm, &chosen, &slots, dots);
                            if best.is_none_or(|(b, _)| fit.error_mm < b.error_mm) {
                                let mut by_slot = [0; 4];
                                for (dot, slot) in chosen.iter().zip(slots) {
                                    by_slot[slot] = *dot;
                                }
                                best = Some((fit, by_slot));
                            }
                        }
                    }
                }
            }
        }
        let Some((fit, by_slot)) = best else {
            return;
        };
        if fit.error_mm > self.params.max_fit_error_mm {
            return;
        }
        let colors = by_slot.map(|dot| dots[dot].1);
        let quality = self.quality(fit.error_mm);
        let candidate = |id, kind, prior: f64| Candidate {
            id,
            position: Point2::from(fit.center_mm / 1000.0),
            heading: wrap_angle(fit.heading),
            kind,
            fit_error_mm: fit.error_mm,
            probability: prior * quality,
            center,
            dots: by_slot.map(Some),
        };
        if let Some(id) = self.table.identify(colors) {
            out.push(candidate(id, MatchKind::Complete, self.params.complete));
            return;
        }
        for slot in 0..4 {
            let mut flipped = colors;
            flipped[slot] = other(flipped[slot]);
            if let Some(id) = self.table.identify(flipped) {
                out.push(candidate(
                    id,
                    MatchKind::MisreadDot { slot },
                    self.params.misread_dot,
                ));
            }
        }
    }

    fn three_dot_candidates(
        &self,
        center: usize,
        center_mm: Vector2<f64>,
        near: &[(f64, usize)],
        dots: &[(Point2<f64>, DotColor)],
        out: &mut Vec<Candidate>,
    ) {
        let n = near.len();
        for a in 0..n {
            for b in a + 1..n {
                for c in b + 1..n {
                    let chosen = [near[a].1, near[b].1, near[c].1];
                    for missing in 0..4 {
                        // The other slots, counter-clockwise from the one after the gap.
                        let present = [1, 2, 3].map(|k| (missing + k) % 4);
                        for first in 0..3 {
                            let slots = [0, 1, 2].map(|k| present[(k + 3 - first) % 3]);
                            let fit = self.fit_slots(center_mm, &chosen, &slots, dots);
                            if fit.error_mm > self.params.max_fit_error_mm {
                                continue;
                            }
                            let mut by_slot = [None; 4];
                            for (dot, slot) in chosen.iter().zip(slots) {
                                by_slot[slot] = Some(*dot);
                            }
                            self.missing_dot_candidates(center, fit, by_slot, missing, dots, out);
                        }
                    }
                }
            }
        }
    }

    fn missing_dot_candidates(
        &self,
        center: usize,
        fit: Fit,
        by_slot: [Option<usize>; 4],
        missing: usize,
        dots: &[(Point2<f64>, DotColor)],
        out: &mut Vec<Candidate>,
    ) {
        let quality = self.quality(fit.error_mm);
        for guess in [DotColor::Green, DotColor::Pink] {
            let colors = std::array::from_fn(|slot| by_slot[slot].map_or(guess, |d| dots[d].1));
            if let Some(id) = self.table.identify(colors) {
                out.push(Candidate {
                    id,
                    position: Point2::from(fit.center_mm / 1000.0),
                    heading: wrap_angle(fit.heading),
                    kind: MatchKind::MissingDot { slot: missing },
                    fit_error_mm: fit.error_mm,
                    probability: self.params.missing_dot * quality,
                    center,
                    dots: by_slot,
                });
            }
        }
    }
}

fn other(color: DotColor) -> DotColor {
    match color {
        DotColor::Green => DotColor::Pink,
        DotColor::Pink => DotColor::Green,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PARAMS: MatchParams = MatchParams {
        ring_tolerance_mm: 20.0,
        fit_sigma_mm: 5.0,
        max_fit_error_mm: 10.0,
        complete: 1.0,
        missing_dot: 0.6,
        misread_dot: 0.4,
    };

    /// The dots of robot `id` at `position` (m) facing `heading`, as blobs.
    fn robot(id: u32, position: Point2<f64>, heading: f64) -> Vec<(Point2<f64>, DotColor)> {
        let table = PatternTable::paper();
        let colors = table.colors(id).expect("id in the table");
        let rotation = Rotation2::new(heading);
        table
            .layout()
            .dots_mm
            .iter()
            .zip(colors)
            .map(|(&[x, y], color)| (position + rotation * Vector2::new(x, y) / 1000.0, color))
            .collect()
    }

    #[test]
    fn complete_patterns_give_id_heading_and_centre() {
        let mut detector = ButterflyDetector::new(PatternTable::paper(), PARAMS);
        for id in 0..12 {
            for heading in [-3.0, -1.0, 0.0, 0.5, 2.0, 3.1] {
                let at = Point2::new(1.0, -0.5);
                let dots = robot(id, at, heading);
                let mut out = Vec::new();
                detector.candidates(&[at], &dots, &mut out);
                assert_eq!(out.len(), 1, "id {id} heading {heading}: {out:?}");
                let c = out[0];
                assert_eq!((c.id, c.kind), (id, MatchKind::Complete));
                assert!(wrap_angle(c.heading - heading).abs() < 1e-9);
                assert!((c.position - at).norm() < 1e-9);
                assert!(c.fit_error_mm < 1e-6 && (c.probability - 1.0).abs() < 1e-9);
                assert_eq!(c.dots, [Some(0), Some(1), Some(2), Some(3)]);
            }
        }
    }

    #[test]
    fn a_missing_dot_gives_the_ids_it_could_be() {
        let mut detector = ButterflyDetector::new(PatternTable::paper(), PARAMS);
        let at = Point2::new(-2.0, 1.0);
        for id in 0..12 {
            for hidden in 0..4 {
                let mut dots = robot(id, at, 0.7);
                dots.remove(hidden);
                let mut out = Vec::new();
                detector.candidates(&[at], &dots, &mut out);
                let right = out
                    .iter()
                    .find(|c| c.id == id && wrap_angle(c.heading - 0.7).abs() < 1e-6);
                let right = right.unwrap_or_else(|| panic!("id {id} hidden {hidden}: {out:?}"));
                assert_eq!(right.kind, MatchKind::MissingDot { slot: hidden });
                assert!((right.probability - 0.6).abs() < 1e-9);
                // A front dot hidden leaves two headings; a rear one, one.
                let headings = out
                    .iter()
                    .map(|c| (c.heading * 1e6).round() as i64)
                    .collect::<std::collections::BTreeSet<_>>();
                let expected = if hidden < 2 { 2 } else { 1 };
                assert_eq!(headings.len(), expected, "id {id} hidden {hidden}: {out:?}");
            }
        }
    }

    #[test]
    fn a_misread_dot_gives_its_neighbours() {
        let mut detector = ButterflyDetector::new(PatternTable::paper(), PARAMS);
        let at = Point2::new(0.0, 0.0);
        // All green is no paper id; its neighbours are the one-pink ids.
        let mut dots = robot(0, at, 0.0);
        dots[0].1 = DotColor::Green;
        let mut out = Vec::new();
        detector.candidates(&[at], &dots, &mut out);
        let mut ids: Vec<u32> = out.iter().map(|c| c.id).collect();
        ids.sort_unstable();
        let table = PatternTable::paper();
        let one_pink: Vec<u32> = (0..12)
            .filter(|&id| {
                let colors = table.colors(id).expect("id");
                colors.iter().filter(|&&c| c == DotColor::Pink).count() == 1
            })
            .collect();
        assert_eq!(ids, one_pink);
        assert!(
            out.iter()
                .all(|c| matches!(c.kind, MatchKind::MisreadDot { .. }))
        );
    }

    #[test]
    fn stray_dots_and_neighbours_do_not_confuse() {
        let mut detector = ButterflyDetector::new(PatternTable::paper(), PARAMS);
        let a = Point2::new(0.0, 0.0);
        let b = Point2::new(0.18, 0.0);
        let mut dots = robot(3, a, 0.3);
        dots.extend(robot(7, b, -2.0));
        // A stray green blob near the ring of `a`, off the layout.
        dots.push((Point2::new(-0.06, -0.02), DotColor::Green));
        let mut out = Vec::new();
        detector.candidates(&[a, b], &dots, &mut out);
        let ids: Vec<(usize, u32)> = out.iter().map(|c| (c.center, c.id)).collect();
        assert_eq!(ids, vec![(0, 3), (1, 7)], "{out:?}");
        // Too few dots: nothing.
        out.clear();
        detector.candidates(&[a], &dots[..2], &mut out);
        assert!(out.is_empty());
    }
}
