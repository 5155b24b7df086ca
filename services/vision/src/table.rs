//! Colour lookup tables baked from the network (paper section 3.1: "a
//! tri-dimensional lookup table ... preloaded with the output of the neural network"),
//! so that classifying a pixel costs a table load instead of a network evaluation.
//!
//! Two kinds:
//!
//! - [`TableKind::Hsv`], the paper's table: 360 x 100 x 100 bins of hue (1°),
//!   saturation (0.01) and value (0.01), 3.6 MB. Each pixel needs an RGB to HSV
//!   conversion (two divisions) and a load that misses the cache.
//! - [`TableKind::Rgb`], indexed directly by the pixel's RGB quantised to 6 bits a
//!   channel: 64³ one-byte bins, 256 KiB, which stays in the L2 cache, and a pixel is
//!   a shift-and-or and one load. The default.
//!
//! Each bin holds the network's class at the bin's centre ([`ColorTable::bin_center`]).
//!
//! # File format
//!
//! Little-endian; a 28-byte header, then one byte a bin (a [`ColorClass`] index):
//!
//! | offset | size | field                                                       |
//! |--------|------|-------------------------------------------------------------|
//! | 0      | 8    | magic `SSLVCTAB`                                            |
//! | 8      | 2    | format version, 1                                           |
//! | 10     | 1    | kind: 0 RGB (6 bits a channel), 1 HSV                       |
//! | 11     | 1    | reserved, 0                                                 |
//! | 12     | 6    | dimensions, three u16: 64, 64, 64 (r, g, b) or 360, 100, 100 (h, s, v) |
//! | 18     | 2    | reserved, 0                                                 |
//! | 20     | 4    | payload length in bytes (the product of the dimensions)     |
//! | 24     | 4    | CRC-32 (IEEE) of bytes 0..24 followed by the payload        |
//! | 28     | n    | payload: bin `(a, b, c)` at `(a * dim1 + b) * dim2 + c`     |

use std::path::Path;

use color_samples::ColorClass;
use serde::{Deserialize, Serialize};

use crate::color::Hsv;
use crate::mlp::Mlp;

/// Bits kept of each channel by the RGB table.
pub const RGB_BITS: u32 = 6;
/// Bins along each channel of the RGB table.
pub const RGB_SIDE: usize = 1 << RGB_BITS;
/// Bins in the RGB table: 262,144.
pub const RGB_LEN: usize = RGB_SIDE * RGB_SIDE * RGB_SIDE;
/// Hue, saturation and value bins of the HSV table.
pub const HSV_DIMENSIONS: [usize; 3] = [360, 100, 100];
/// Bins in the HSV table: 3,600,000.
pub const HSV_LEN: usize = HSV_DIMENSIONS[0] * HSV_DIMENSIONS[1] * HSV_DIMENSIONS[2];

const MAGIC: &[u8; 8] = b"SSLVCTAB";
const VERSION: u16 = 1;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 28;

/// The RGB table's index of a pixel: the top 6 bits of red, green and blue.
#[inline(always)]
pub fn rgb_index(r: u8, g: u8, b: u8) -> usize {
    let shift = 8 - RGB_BITS;
    ((usize::from(r >> shift) << (2 * RGB_BITS)) | (usize::from(g >> shift) << RGB_BITS))
        | usize::from(b >> shift)
}

/// The HSV table's index of a colour.
#[inline(always)]
pub fn hsv_index(hsv: Hsv) -> usize {
    let [h_bins, s_bins, v_bins] = HSV_DIMENSIONS;
    // Saturating float-to-int casts (NaN gives 0); to i32, which x86 converts in one
    // instruction where usize takes several.
    let bin = |value: f32, bins: usize| (value as i32).clamp(0, bins as i32 - 1) as usize;
    let h = bin(hsv.h_deg, h_bins);
    let s = bin(hsv.s * s_bins as f32, s_bins);
    let v = bin(hsv.v * v_bins as f32, v_bins);
    (h * s_bins + s) * v_bins + v
}

/// Which colour space a table is indexed by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TableKind {
    /// RGB, 6 bits a channel (64³ bins): one load a pixel, cache resident.
    #[default]
    Rgb,
    /// The paper's HSV table (360 x 100 x 100 bins).
    Hsv,
}

impl TableKind {
    /// Bins along each axis.
    pub fn dimensions(self) -> [usize; 3] {
        match self {
            Self::Rgb => [RGB_SIDE; 3],
            Self::Hsv => HSV_DIMENSIONS,
        }
    }

    /// Bins in all.
    pub fn bin_count(self) -> usize {
        self.dimensions().iter().product()
    }

    fn code(self) -> u8 {
        match self {
            Self::Rgb => 0,
            Self::Hsv => 1,
        }
    }

    fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(Self::Rgb),
            1 => Some(Self::Hsv),
            _ => None,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Rgb => "rgb",
            Self::Hsv => "hsv",
        }
    }
}

impl std::fmt::Display for TableKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Why table bytes are not a usable table.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// Fewer bytes than the header, or than the header says the payload has.
    #[error("colour table is truncated: {found} bytes, {needed} needed")]
    Truncated {
        /// Bytes needed.
        needed: usize,
        /// Bytes there.
        found: usize,
    },
    /// More bytes than header and payload.
    #[error("colour table has {extra} bytes after its payload")]
    TrailingBytes {
        /// Bytes too many.
        extra: usize,
    },
    /// The file does not start with the magic.
    #[error("not a colour table: the file does not start with \"SSLVCTAB\"")]
    BadMagic,
    /// A format version this code does not read.
    #[error("colour table format version {0} is not supported (this reads version 1)")]
    UnsupportedVersion(u16),
    /// A kind code that is neither RGB nor HSV.
    #[error("colour table kind code {0} is unknown (0 rgb, 1 hsv)")]
    UnknownKind(u8),
    /// A table of another kind than asked for.
    #[error("colour table is of kind {found}, but {expected} was asked for")]
    WrongKind {
        /// The kind asked for.
        expected: TableKind,
        /// The kind in the file.
        found: TableKind,
    },
    /// Dimensions that do not fit the kind.
    #[error("{kind} colour table has dimensions {found:?}, expected {expected:?}")]
    WrongDimensions {
        /// The kind.
        kind: TableKind,
        /// Dimensions in the header.
        found: [usize; 3],
        /// Dimensions of that kind.
        expected: [usize; 3],
    },
    /// A payload length that is not the number of bins.
    #[error(
        "colour table header declares a {declared}-byte payload, but a {kind} table has {expected} bins"
    )]
    WrongPayloadLength {
        /// The kind.
        kind: TableKind,
        /// Length in the header.
        declared: usize,
        /// Bins of the kind.
        expected: usize,
    },
    /// The checksum does not match: the bytes were damaged.
    #[error("colour table checksum mismatch: stored {stored:#010x}, computed {computed:#010x}")]
    Checksum {
        /// CRC in the header.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// A bin holds a byte that is no class.
    #[error("colour table bin {bin} holds {value}, which is no colour class (0..=6)")]
    BadClass {
        /// Index of the bin.
        bin: usize,
        /// Its byte.
        value: u8,
    },
    /// The file could not be read or written.
    #[error("colour table file {path}")]
    Io {
        /// The file.
        path: String,
        /// What the system said.
        source: std::io::Error,
    },
}

/// A colour lookup table: pixel to [`ColorClass`].
#[derive(Clone, PartialEq, Eq)]
pub struct ColorTable {
    kind: TableKind,
    /// One class index a bin, `kind.bin_count()` of them.
    bins: Box<[u8]>,
}

impl std::fmt::Debug for ColorTable {
    /// The kind and how many bins hold each class; not the bins.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ColorTable")
            .field("kind", &self.kind)
            .field("histogram", &self.histogram())
            .finish()
    }
}

impl ColorTable {
    /// A table of `kind` whose every bin holds `classify` of the bin's centre.
    pub fn bake_with(kind: TableKind, mut classify: impl FnMut(Hsv) -> ColorClass) -> Self {
        let bins: Box<[u8]> = match kind {
            TableKind::Rgb => (0..RGB_LEN)
                .map(|i| {
                    let channel = |shift: u32| ((i >> shift) & (RGB_SIDE - 1)) as u8;
                    let (r, g, b) = (channel(2 * RGB_BITS), channel(RGB_BITS), channel(0));
                    classify(rgb_bin_center(r, g, b)).index()
                })
                .collect(),
            TableKind::Hsv => {
                let [h_bins, s_bins, v_bins] = HSV_DIMENSIONS;
                let mut bins = Vec::with_capacity(HSV_LEN);
                for h in 0..h_bins {
                    for s in 0..s_bins {
                        for v in 0..v_bins {
                            bins.push(classify(hsv_bin_center(h, s, v)).index());
                        }
                    }
                }
                bins.into_boxed_slice()
            }
        };
        Self { kind, bins }
    }

    /// The network's table (section 3.1): every bin holds `mlp`'s class at its centre.
    pub fn bake(mlp: &Mlp, kind: TableKind) -> Self {
        Self::bake_with(kind, |hsv| mlp.classify(hsv))
    }

    /// Which kind of table this is.
    pub fn kind(&self) -> TableKind {
        self.kind
    }

    /// The bins, one class index each, in file order.
    pub fn bins(&self) -> &[u8] {
        &self.bins
    }

    /// How many bins hold each class, in class order.
    pub fn histogram(&self) -> [usize; ColorClass::COUNT] {
        let mut counts = [0; ColorClass::COUNT];
        for &bin in self.bins.iter() {
            if let Some(count) = counts.get_mut(usize::from(bin)) {
                *count += 1;
            }
        }
        counts
    }

    /// The class of an 8-bit RGB pixel.
    #[inline]
    pub fn classify(&self, rgb: [u8; 3]) -> ColorClass {
        let [r, g, b] = rgb;
        let index = match self.kind {
            TableKind::Rgb => rgb_index(r, g, b),
            TableKind::Hsv => hsv_index(Hsv::from_rgb(rgb)),
        };
        self.bins
            .get(index)
            .copied()
            .and_then(ColorClass::from_index)
            .unwrap_or(ColorClass::Background)
    }

    /// The colour the bin that holds `rgb` was baked at: what the network must be
    /// shown to give the table's answer for `rgb`.
    pub fn bin_center(kind: TableKind, rgb: [u8; 3]) -> Hsv {
        let [r, g, b] = rgb;
        match kind {
            TableKind::Rgb => {
                let shift = 8 - RGB_BITS;
                rgb_bin_center(r >> shift, g >> shift, b >> shift)
            }
            TableKind::Hsv => {
                let index = hsv_index(Hsv::from_rgb(rgb));
                let [_, s_bins, v_bins] = HSV_DIMENSIONS;
                hsv_bin_center(
                    index / (s_bins * v_bins),
                    index / v_bins % s_bins,
                    index % v_bins,
                )
            }
        }
    }

    /// The RGB table's bins as a fixed-size array, which lets the per-pixel loop index
    /// without bounds checks; `None` for an HSV table.
    pub(crate) fn rgb_bins(&self) -> Option<&[u8; RGB_LEN]> {
        match self.kind {
            TableKind::Rgb => self.bins.as_ref().try_into().ok(),
            TableKind::Hsv => None,
        }
    }

    /// The HSV table's bins; `None` for an RGB table.
    pub(crate) fn hsv_bins(&self) -> Option<&[u8; HSV_LEN]> {
        match self.kind {
            TableKind::Hsv => self.bins.as_ref().try_into().ok(),
            TableKind::Rgb => None,
        }
    }

    /// The table in the [module's file format](self).
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut bytes = Vec::with_capacity(HEADER_LEN + self.bins.len());
        bytes.extend_from_slice(MAGIC);
        bytes.extend_from_slice(&VERSION.to_le_bytes());
        bytes.push(self.kind.code());
        bytes.push(0);
        for dimension in self.kind.dimensions() {
            // Dimensions are at most 360.
            bytes.extend_from_slice(&(dimension as u16).to_le_bytes());
        }
        bytes.extend_from_slice(&0u16.to_le_bytes());
        bytes.extend_from_slice(&(self.bins.len() as u32).to_le_bytes());
        let crc = checksum(&bytes, &self.bins);
        bytes.extend_from_slice(&crc.to_le_bytes());
        bytes.extend_from_slice(&self.bins);
        bytes
    }

    /// Reads a table in the [module's file format](self); the error names what is
    /// wrong with the bytes.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, TableError> {
        let header = bytes.get(..HEADER_LEN).ok_or(TableError::Truncated {
            needed: HEADER_LEN,
            found: bytes.len(),
        })?;
        let u16_at = |at: usize| u16::from_le_bytes([header[at], header[at + 1]]);
        let u32_at = |at: usize| {
            u32::from_le_bytes([header[at], header[at + 1], header[at + 2], header[at + 3]])
        };
        if &header[..8] != MAGIC {
            return Err(TableError::BadMagic);
        }
        let version = u16_at(8);
        if version != VERSION {
            return Err(TableError::UnsupportedVersion(version));
        }
        let kind = TableKind::from_code(header[10]).ok_or(TableError::UnknownKind(header[10]))?;
        let found = [12, 14, 16].map(|at| usize::from(u16_at(at)));
        if found != kind.dimensions() {
            return Err(TableError::WrongDimensions {
                kind,
                found,
                expected: kind.dimensions(),
            });
        }
        let declared = u32_at(20) as usize;
        if declared != kind.bin_count() {
            return Err(TableError::WrongPayloadLength {
                kind,
                declared,
                expected: kind.bin_count(),
            });
        }
        let needed = HEADER_LEN + declared;
        if bytes.len() < needed {
            return Err(TableError::Truncated {
                needed,
                found: bytes.len(),
            });
        }
        if bytes.len() > needed {
            return Err(TableError::TrailingBytes {
                extra: bytes.len() - needed,
            });
        }
        let payload = &bytes[HEADER_LEN..];
        let stored = u32_at(24);
        let computed = checksum(&header[..24], payload);
        if stored != computed {
            return Err(TableError::Checksum { stored, computed });
        }
        if let Some(bin) = payload
            .iter()
            .position(|&b| ColorClass::from_index(b).is_none())
        {
            return Err(TableError::BadClass {
                bin,
                value: payload[bin],
            });
        }
        Ok(Self {
            kind,
            bins: payload.into(),
        })
    }

    /// Reads a table of `expected` kind from `bytes`.
    pub fn from_bytes_of_kind(bytes: &[u8], expected: TableKind) -> Result<Self, TableError> {
        let table = Self::from_bytes(bytes)?;
        if table.kind != expected {
            return Err(TableError::WrongKind {
                expected,
                found: table.kind,
            });
        }
        Ok(table)
    }

    /// Reads a table file of `expected` kind.
    pub fn read(path: &Path, expected: TableKind) -> Result<Self, TableError> {
        let bytes = std::fs::read(path).map_err(|source| TableError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_bytes_of_kind(&bytes, expected)
    }

    /// Writes the table to a file.
    pub fn write(&self, path: &Path) -> Result<(), TableError> {
        std::fs::write(path, self.to_bytes()).map_err(|source| TableError::Io {
            path: path.display().to_string(),
            source,
        })
    }
}

/// Centre of RGB bin `(r, g, b)` (each 0..64): `4 b + 1.5` on the 0..255 scale.
fn rgb_bin_center(r: u8, g: u8, b: u8) -> Hsv {
    let width = (1u32 << (8 - RGB_BITS)) as f32;
    let center = |bin: u8| f32::from(bin) * width + (width - 1.0) / 2.0;
    Hsv::from_rgb_f32([center(r), center(g), center(b)])
}

/// Centre of HSV bin `(h, s, v)`.
fn hsv_bin_center(h: usize, s: usize, v: usize) -> Hsv {
    let [_, s_bins, v_bins] = HSV_DIMENSIONS;
    Hsv {
        h_deg: h as f32 + 0.5,
        s: (s as f32 + 0.5) / s_bins as f32,
        v: (v as f32 + 0.5) / v_bins as f32,
    }
}

fn checksum(header: &[u8], payload: &[u8]) -> u32 {
    let mut hasher = crc32fast::Hasher::new();
    hasher.update(header);
    hasher.update(payload);
    hasher.finalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A table that calls saturated colours by hue and the rest background.
    fn by_hue(hsv: Hsv) -> ColorClass {
        if hsv.s < 0.5 || hsv.v < 0.2 {
            return ColorClass::Background;
        }
        match hsv.h_deg {
            h if h < 40.0 => ColorClass::Orange,
            h if h < 80.0 => ColorClass::Yellow,
            h if h < 160.0 => ColorClass::Green,
            h if h < 200.0 => ColorClass::Cyan,
            h if h < 280.0 => ColorClass::Blue,
            _ => ColorClass::Pink,
        }
    }

    #[test]
    fn rgb_index_keeps_the_top_six_bits() {
        assert_eq!(rgb_index(0, 0, 0), 0);
        assert_eq!(rgb_index(255, 255, 255), RGB_LEN - 1);
        assert_eq!(rgb_index(4, 0, 0), 1 << 12);
        assert_eq!(rgb_index(3, 7, 8), (1 << 6) | 2);
    }

    #[test]
    fn hsv_index_stays_in_the_table() {
        for hsv in [
            Hsv::default(),
            Hsv {
                h_deg: 359.99,
                s: 1.0,
                v: 1.0,
            },
            Hsv {
                h_deg: f32::NAN,
                s: -1.0,
                v: 7.0,
            },
        ] {
            assert!(hsv_index(hsv) < HSV_LEN, "{hsv:?}");
        }
    }

    #[test]
    fn both_kinds_answer_like_the_classifier_at_bin_centres() {
        for kind in [TableKind::Rgb, TableKind::Hsv] {
            let table = ColorTable::bake_with(kind, by_hue);
            assert_eq!(table.bins().len(), kind.bin_count());
            for rgb in [[235, 102, 15], [219, 199, 31], [28, 69, 199], [51, 107, 56]] {
                let expected = by_hue(ColorTable::bin_center(kind, rgb));
                assert_eq!(table.classify(rgb), expected, "{kind} {rgb:?}");
            }
            assert_eq!(table.classify([235, 102, 15]), ColorClass::Orange);
            assert_eq!(table.classify([28, 69, 199]), ColorClass::Blue);
        }
    }

    #[test]
    fn bytes_round_trip() {
        let table = ColorTable::bake_with(TableKind::Rgb, by_hue);
        let bytes = table.to_bytes();
        assert_eq!(bytes.len(), HEADER_LEN + RGB_LEN);
        assert_eq!(ColorTable::from_bytes(&bytes).expect("valid"), table);
        let path = std::env::temp_dir().join(format!("vision-table-{}.bin", std::process::id()));
        table.write(&path).expect("writes");
        assert_eq!(
            ColorTable::read(&path, TableKind::Rgb).expect("reads"),
            table
        );
        let error = ColorTable::read(&path, TableKind::Hsv).expect_err("wrong kind");
        assert!(error.to_string().contains("kind rgb"), "{error}");
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn damaged_bytes_are_named() {
        let table = ColorTable::bake_with(TableKind::Rgb, by_hue);
        let good = table.to_bytes();
        let expect = |bytes: &[u8], text: &str| {
            let error = ColorTable::from_bytes(bytes).expect_err(text).to_string();
            assert!(error.contains(text), "{error} lacks {text:?}");
        };
        expect(&[], "truncated: 0 bytes, 28 needed");
        expect(&good[..HEADER_LEN - 1], "truncated");
        expect(
            &good[..good.len() - 1],
            "truncated: 262171 bytes, 262172 needed",
        );
        let mut long = good.clone();
        long.push(0);
        expect(&long, "1 bytes after");
        let mut magic = good.clone();
        magic[0] = b'X';
        expect(&magic, "SSLVCTAB");
        let mut version = good.clone();
        version[8] = 2;
        expect(&version, "version 2");
        let mut kind = good.clone();
        kind[10] = 7;
        expect(&kind, "kind code 7");
        let mut dims = good.clone();
        dims[12] = 32;
        expect(&dims, "dimensions [32, 64, 64]");
        let mut hsv_header = good.clone();
        hsv_header[10] = 1;
        expect(&hsv_header, "hsv colour table has dimensions");
        let mut length = good.clone();
        length[20] = 1;
        expect(&length, "262145-byte payload");
        let mut flipped = good.clone();
        flipped[HEADER_LEN + 1000] ^= 1;
        expect(&flipped, "checksum mismatch");
        let mut reserved = good.clone();
        reserved[11] = 1;
        expect(&reserved, "checksum mismatch");
        // A bin that is no class, with a checksum that matches.
        let mut bad_class = good;
        bad_class[HEADER_LEN + 5] = 9;
        let crc = checksum(&bad_class[..24], &bad_class[HEADER_LEN..]);
        bad_class[24..28].copy_from_slice(&crc.to_le_bytes());
        expect(&bad_class, "bin 5 holds 9");
        let error =
            ColorTable::read(Path::new("/nonexistent/t.bin"), TableKind::Rgb).expect_err("missing");
        assert!(error.to_string().contains("/nonexistent/t.bin"));
    }
}
