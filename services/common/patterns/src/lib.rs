//! The butterfly pattern on every robot's top (paper section 3.3): a centre dot in the
//! team's colour (yellow or blue) and four dots, each green or pink, whose combination
//! names the robot. The simulator's renderer paints these dots and vision reads them
//! back, so both take the geometry and the id table from here and cannot disagree.
//!
//! The heading follows from the layout, not the colours: the two front dots are
//! further apart than the two rear ones (section 3.3).
//!
//! Dots are numbered in a fixed order, counter-clockwise seen from above starting at
//! the front right: 0 front-right, 1 front-left, 2 back-left, 3 back-right. A colour
//! combination is written as a 4-bit code whose bit `i` is set when dot `i` is pink.

#![forbid(unsafe_code)]

use serde::{Deserialize, Serialize};

/// Colour of one of the four identification dots.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DotColor {
    /// Green.
    Green,
    /// Pink (magenta).
    Pink,
}

/// Where the dots lie on the robot's top, in millimetres in the robot frame (x forward,
/// y to the left, origin at the robot's centre).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DotLayout {
    /// Radius of the centre (team) dot, mm.
    pub center_radius_mm: f64,
    /// Radius of each of the four identification dots, mm.
    pub dot_radius_mm: f64,
    /// Centres of the four dots, `[x, y]` in mm, in dot order (front-right, front-left,
    /// back-left, back-right).
    pub dots_mm: [[f64; 2]; 4],
}

impl DotLayout {
    /// The four dots' centres lie on a circle of this radius, mm.
    pub const RING_RADIUS_MM: f64 = 65.0;
    /// The front dots lie this far either side of straight ahead, degrees.
    pub const FRONT_ANGLE_DEG: f64 = 60.0;
    /// The rear dots lie this far either side of straight ahead, degrees.
    pub const REAR_ANGLE_DEG: f64 = 140.0;

    /// The butterfly: a 25 mm centre dot and 20 mm dots on a 65 mm circle, the front
    /// pair at ±60° from forward (113 mm apart) and the rear pair at ±140° (84 mm
    /// apart). Everything fits inside a 90 mm round hull cut flat at 65 mm in front.
    pub fn butterfly() -> Self {
        let at = |angle_deg: f64| {
            let (sin, cos) = angle_deg.to_radians().sin_cos();
            [Self::RING_RADIUS_MM * cos, Self::RING_RADIUS_MM * sin]
        };
        Self {
            center_radius_mm: 25.0,
            dot_radius_mm: 20.0,
            dots_mm: [
                at(-Self::FRONT_ANGLE_DEG),
                at(Self::FRONT_ANGLE_DEG),
                at(Self::REAR_ANGLE_DEG),
                at(-Self::REAR_ANGLE_DEG),
            ],
        }
    }

    /// Distance between the centres of the two front dots, mm.
    pub fn front_spacing_mm(&self) -> f64 {
        distance(self.dots_mm[0], self.dots_mm[1])
    }

    /// Distance between the centres of the two rear dots, mm.
    pub fn rear_spacing_mm(&self) -> f64 {
        distance(self.dots_mm[2], self.dots_mm[3])
    }
}

impl Default for DotLayout {
    fn default() -> Self {
        Self::butterfly()
    }
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Which id table the robots wear, as chosen in the configuration (`"paper"` or
/// `"standard"`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PatternSet {
    /// The paper's twelve ids (section 3.3).
    #[default]
    Paper,
    /// All sixteen combinations, as the current rules use.
    Standard,
}

impl PatternSet {
    /// The table of this set.
    pub fn table(self) -> PatternTable {
        PatternTable {
            set: self,
            codes: match self {
                Self::Paper => &PAPER_CODES,
                Self::Standard => &STANDARD_CODES,
            },
            layout: DotLayout::butterfly(),
        }
    }
}

/// Codes (bit `i` set: dot `i` pink) of the paper's ids 0..=11, in id order.
///
/// Of the 16 combinations, the two single-colour ones go (section 3.3: "using only 2
/// different colors"), and so do front-pink/rear-green (`0b0011`) and
/// front-green/rear-pink (`0b1100`). Dropping a complementary pair of two-and-two codes
/// leaves the fewest pairs of ids that one misread dot turns into each other (16 such
/// pairs; dropping any other two leaves at least 17) and spreads them evenly (every
/// one-or-three-pink code has exactly two neighbours). Of the three such pairs this one
/// is also the pair a heading misread by 180° would swap.
const PAPER_CODES: [u8; 12] = [1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14];

/// Codes of the standard ids 0..=15: the id is the code.
const STANDARD_CODES: [u8; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15];

/// Robot id to dot colours and back, with the layout the colours are painted in.
#[derive(Clone, Debug, PartialEq)]
pub struct PatternTable {
    set: PatternSet,
    codes: &'static [u8],
    layout: DotLayout,
}

impl PatternTable {
    /// The paper's twelve ids.
    pub fn paper() -> Self {
        PatternSet::Paper.table()
    }

    /// All sixteen combinations; id `n` has dot `i` pink when bit `i` of `n` is set.
    pub fn standard() -> Self {
        PatternSet::Standard.table()
    }

    /// Which set this table is.
    pub fn set(&self) -> PatternSet {
        self.set
    }

    /// Where the dots lie.
    pub fn layout(&self) -> &DotLayout {
        &self.layout
    }

    /// Number of ids; they run from 0 to `len() - 1`.
    pub fn len(&self) -> usize {
        self.codes.len()
    }

    /// True if the table has no ids (never, for the built-in sets).
    pub fn is_empty(&self) -> bool {
        self.codes.is_empty()
    }

    /// The colours of robot `id`'s four dots, in dot order, or `None` if the table has
    /// no such id.
    pub fn colors(&self, id: u32) -> Option<[DotColor; 4]> {
        let code = *self.codes.get(usize::try_from(id).ok()?)?;
        Some(std::array::from_fn(|dot| {
            if (code >> dot) & 1 == 1 {
                DotColor::Pink
            } else {
                DotColor::Green
            }
        }))
    }

    /// The id whose dots show `colors` (in dot order), or `None` if no id does.
    pub fn identify(&self, colors: [DotColor; 4]) -> Option<u32> {
        let code = colors.iter().enumerate().fold(0u8, |code, (dot, color)| {
            code | (u8::from(*color == DotColor::Pink) << dot)
        });
        let id = self.codes.iter().position(|&c| c == code)?;
        u32::try_from(id).ok()
    }
}

impl Default for PatternTable {
    fn default() -> Self {
        Self::paper()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::de::IntoDeserializer;
    use serde::de::value::{Error, StrDeserializer};
    use std::collections::HashSet;

    #[test]
    fn every_id_has_its_own_colours_and_reads_back() {
        for (table, expected) in [(PatternTable::paper(), 12), (PatternTable::standard(), 16)] {
            assert_eq!(table.len(), expected);
            let mut seen = HashSet::new();
            for id in 0..table.len() as u32 {
                let colors = table.colors(id).expect("id in the table");
                assert!(seen.insert(colors), "id {id} repeats {colors:?}");
                assert_eq!(table.identify(colors), Some(id));
            }
            assert_eq!(table.colors(expected as u32), None);
            assert_eq!(table.colors(u32::MAX), None);
        }
    }

    #[test]
    fn paper_table_uses_both_colours_on_every_robot() {
        use DotColor::{Green as G, Pink as P};
        let table = PatternTable::paper();
        for id in 0..table.len() as u32 {
            let colors = table.colors(id).expect("id in the table");
            assert!(
                colors.contains(&G) && colors.contains(&P),
                "id {id}: {colors:?}"
            );
        }
        for dropped in [[G; 4], [P; 4], [P, P, G, G], [G, G, P, P]] {
            assert_eq!(table.identify(dropped), None, "{dropped:?}");
        }
        assert_eq!(table.colors(0), Some([P, G, G, G]));
        assert_eq!(table.colors(11), Some([G, P, P, P]));
        assert_eq!(PatternTable::standard().colors(5), Some([P, G, P, G]));
    }

    #[test]
    fn paper_ids_are_well_separated() {
        // Pairs of ids one misread dot confuses: 16, and every code has 2 or 4.
        let codes = PAPER_CODES;
        let neighbours = |a: u8| codes.iter().filter(|&&b| (a ^ b).count_ones() == 1).count();
        let pairs: usize = codes.iter().map(|&a| neighbours(a)).sum::<usize>() / 2;
        assert_eq!(pairs, 16);
        for &code in &codes {
            let expected = if code.count_ones() == 2 { 4 } else { 2 };
            assert_eq!(neighbours(code), expected, "code {code:04b}");
        }
    }

    #[test]
    fn layout_fits_the_top_without_overlaps() {
        let layout = DotLayout::butterfly();
        let (hull_mm, front_mm) = (90.0, 65.0);
        let mut discs = vec![([0.0, 0.0], layout.center_radius_mm)];
        discs.extend(layout.dots_mm.iter().map(|&c| (c, layout.dot_radius_mm)));
        for (i, &(center, radius)) in discs.iter().enumerate() {
            assert!(
                distance(center, [0.0, 0.0]) + radius <= hull_mm - 4.0,
                "disc {i}"
            );
            assert!(center[0] + radius <= front_mm - 10.0, "disc {i}");
            for (j, &(other, other_radius)) in discs.iter().enumerate().skip(i + 1) {
                let gap = distance(center, other) - radius - other_radius;
                assert!(gap >= 15.0, "discs {i} and {j} are {gap} mm apart");
            }
        }
    }

    #[test]
    fn layout_order_and_asymmetry_give_the_heading() {
        let layout = DotLayout::butterfly();
        let [fr, fl, bl, br] = layout.dots_mm;
        assert!(fr[0] > 0.0 && fr[1] < 0.0, "front-right {fr:?}");
        assert!(fl[0] > 0.0 && fl[1] > 0.0, "front-left {fl:?}");
        assert!(bl[0] < 0.0 && bl[1] > 0.0, "back-left {bl:?}");
        assert!(br[0] < 0.0 && br[1] < 0.0, "back-right {br:?}");
        // 2 * 65 * sin(60°) and 2 * 65 * sin(40°).
        assert!((layout.front_spacing_mm() - 112.583).abs() < 1e-3);
        assert!((layout.rear_spacing_mm() - 83.562).abs() < 1e-3);
        // Three pixels apart at 8 mm a pixel.
        assert!(layout.front_spacing_mm() - layout.rear_spacing_mm() > 24.0);
    }

    #[test]
    fn pattern_set_reads_from_config_names() {
        let read = |name: &str| {
            let deserializer: StrDeserializer<Error> = name.into_deserializer();
            PatternSet::deserialize(deserializer)
        };
        assert_eq!(read("paper").ok(), Some(PatternSet::Paper));
        assert_eq!(read("standard").ok(), Some(PatternSet::Standard));
        assert!(read("Paper").is_err());
        assert_eq!(PatternSet::default().table(), PatternTable::paper());
        assert_eq!(PatternTable::standard().set(), PatternSet::Standard);
    }
}
