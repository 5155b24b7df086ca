//! Blobs from classified pixels (paper section 3.2, after CMVision): each row is
//! classified and run-length encoded in one pass, keeping only runs of colours of
//! interest; runs of one class that overlap in adjacent rows (4-connectivity) are
//! joined by union-find; each resulting region gives a [`Blob`] with its class, area,
//! bounding box and centroid.
//!
//! A frame is mostly background, so there are few runs and everything after the
//! first pass touches little memory. [`BlobDetector`] keeps its buffers between frames:
//! after the first frames it allocates nothing. The three phases are separate methods
//! ([`BlobDetector::encode_frame`], [`BlobDetector::connect`],
//! [`BlobDetector::extract`]) so that each can be timed.
//!
//! Union-find keeps every run's parent at a lower index than the run (a union hangs the
//! later root under the earlier one), so one pass in run order resolves every run to
//! its root without recursion.

use std::cmp::{Ordering, Reverse};

use color_samples::ColorClass;
use ipc_types::{CameraFrame, RGB8_BYTES_PER_PIXEL};
use nalgebra::Point2;

use crate::color::Hsv;
use crate::error::VisionError;
use crate::table::{ColorTable, hsv_index, rgb_index};

const BACKGROUND: u8 = ColorClass::Background as u8;

/// Pixels of one class, left to right in one row: `x_start..x_end` of row `y`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    /// Row.
    pub y: u16,
    /// First pixel.
    pub x_start: u16,
    /// One past the last pixel.
    pub x_end: u16,
    /// The pixels' class (never background).
    pub class: ColorClass,
}

/// Smallest rectangle holding a blob, pixel coordinates inclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BoundingBox {
    /// Leftmost column.
    pub x_min: u32,
    /// Top row.
    pub y_min: u32,
    /// Rightmost column.
    pub x_max: u32,
    /// Bottom row.
    pub y_max: u32,
}

/// A 4-connected region of pixels of one class.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blob {
    /// The pixels' class.
    pub class: ColorClass,
    /// Number of pixels.
    pub area_px: u32,
    /// Where it lies.
    pub bbox: BoundingBox,
    /// Mean of the pixel centres (pixel `(i, j)` has its centre at `(i + 0.5, j + 0.5)`).
    pub centroid_px: Point2<f64>,
}

/// The order of [`BlobDetector::blobs`]: by class, largest first, then top-left first.
pub fn blob_order(a: &Blob, b: &Blob) -> Ordering {
    let key = |blob: &Blob| {
        (
            blob.class,
            Reverse(blob.area_px),
            blob.bbox.y_min,
            blob.bbox.x_min,
            blob.bbox.y_max,
            blob.bbox.x_max,
        )
    };
    key(a)
        .cmp(&key(b))
        .then(a.centroid_px.y.total_cmp(&b.centroid_px.y))
        .then(a.centroid_px.x.total_cmp(&b.centroid_px.x))
}

/// Sums over a region's pixels, exact in integers.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Moments {
    area: u64,
    /// Sum of `2 x + 1` (twice the pixel centres' x).
    sum_x2: u64,
    /// Sum of `2 y + 1`.
    sum_y2: u64,
    bbox: BoundingBox,
}

impl Moments {
    pub(crate) fn new(x: u32, y: u32) -> Self {
        Self {
            area: 0,
            sum_x2: 0,
            sum_y2: 0,
            bbox: BoundingBox {
                x_min: x,
                y_min: y,
                x_max: x,
                y_max: y,
            },
        }
    }

    /// Adds pixels `x_start..x_end` of row `y`.
    pub(crate) fn add_span(&mut self, y: u32, x_start: u32, x_end: u32) {
        let n = u64::from(x_end - x_start);
        self.area += n;
        self.sum_x2 += n * u64::from(x_start + x_end);
        self.sum_y2 += n * (2 * u64::from(y) + 1);
        let bbox = &mut self.bbox;
        bbox.x_min = bbox.x_min.min(x_start);
        bbox.x_max = bbox.x_max.max(x_end - 1);
        bbox.y_min = bbox.y_min.min(y);
        bbox.y_max = bbox.y_max.max(y);
    }

    pub(crate) fn area(&self) -> u64 {
        self.area
    }

    pub(crate) fn blob(&self, class: ColorClass) -> Blob {
        let twice_area = 2.0 * self.area as f64;
        Blob {
            class,
            area_px: u32::try_from(self.area).unwrap_or(u32::MAX),
            bbox: self.bbox,
            centroid_px: Point2::new(
                self.sum_x2 as f64 / twice_area,
                self.sum_y2 as f64 / twice_area,
            ),
        }
    }
}

/// Run-length encoding, union-find and blob statistics with buffers kept between
/// frames.
#[derive(Clone, Debug, Default)]
pub struct BlobDetector {
    runs: Vec<Run>,
    /// Row `y`'s runs are `runs[row_starts[y]..row_starts[y + 1]]`.
    row_starts: Vec<u32>,
    /// Union-find parent of each run; after `extract`, its root.
    parent: Vec<u32>,
    /// Index into `moments` of each run's region.
    region: Vec<u32>,
    moments: Vec<(ColorClass, Moments)>,
    blobs: Vec<Blob>,
    /// `blobs` of class `c` are `blobs[class_starts[c]..class_starts[c + 1]]`.
    class_starts: [usize; ColorClass::COUNT + 1],
}

impl BlobDetector {
    /// A detector with empty buffers.
    pub fn new() -> Self {
        Self::default()
    }

    /// Phase 1: classifies every pixel of `frame` with `table` and run-length encodes
    /// each row. Fails, naming the problem, if the frame's layout is invalid.
    pub fn encode_frame(
        &mut self,
        frame: &CameraFrame,
        table: &ColorTable,
    ) -> Result<(), VisionError> {
        frame.validate()?;
        let (width, height) = (frame.width as usize, frame.height as usize);
        let stride = frame.stride_bytes as usize;
        let row_bytes = width * RGB8_BYTES_PER_PIXEL;
        self.begin(height);
        for y in 0..height {
            let start = y * stride;
            let row = frame
                .pixels
                .get(start..start + row_bytes)
                .ok_or(VisionError::RowOutsideBuffer { row: y as u32 })?;
            self.row_starts.push(self.runs.len() as u32);
            // validate() bounds the image to 1280 x 1024, so rows and columns fit u16.
            let y = y as u16;
            if let Some(bins) = table.rgb_bins() {
                let classes = row
                    .chunks_exact(RGB8_BYTES_PER_PIXEL)
                    .map(|p| bins[rgb_index(p[0], p[1], p[2])]);
                encode_row(&mut self.runs, y, classes);
            } else if let Some(bins) = table.hsv_bins() {
                let classes = row.chunks_exact(RGB8_BYTES_PER_PIXEL).map(|p| {
                    let hsv = Hsv::from_rgb([p[0], p[1], p[2]]);
                    bins.get(hsv_index(hsv)).copied().unwrap_or(BACKGROUND)
                });
                encode_row(&mut self.runs, y, classes);
            }
        }
        self.row_starts.push(self.runs.len() as u32);
        Ok(())
    }

    /// Phase 1 for an image that is already classified: `labels` holds `width` x
    /// `height` classes, row by row. For tests and benchmarks without a colour table.
    pub fn encode_labels(
        &mut self,
        labels: &[ColorClass],
        width: usize,
        height: usize,
    ) -> Result<(), VisionError> {
        let max = usize::from(u16::MAX);
        if width == 0 || height == 0 || width > max || height > max {
            return Err(VisionError::LabelImageSize { width, height });
        }
        if width.checked_mul(height) != Some(labels.len()) {
            return Err(VisionError::LabelImageLength {
                width,
                height,
                len: labels.len(),
            });
        }
        self.begin(height);
        for (y, row) in labels.chunks_exact(width).enumerate() {
            self.row_starts.push(self.runs.len() as u32);
            encode_row(&mut self.runs, y as u16, row.iter().map(|&c| c as u8));
        }
        self.row_starts.push(self.runs.len() as u32);
        Ok(())
    }

    fn begin(&mut self, height: usize) {
        self.runs.clear();
        self.row_starts.clear();
        self.row_starts.reserve(height + 1);
    }

    /// Phase 2: joins runs of one class that overlap in adjacent rows.
    pub fn connect(&mut self) {
        self.parent.clear();
        self.parent.extend(0..self.runs.len() as u32);
        for rows in self.row_starts.windows(3) {
            let (above, below) = (
                rows[0] as usize..rows[1] as usize,
                rows[1] as usize..rows[2] as usize,
            );
            let (mut i, mut j) = (above.start, below.start);
            while i < above.end && j < below.end {
                let (a, b) = (self.runs[i], self.runs[j]);
                if a.x_end <= b.x_start {
                    i += 1;
                } else if b.x_end <= a.x_start {
                    j += 1;
                } else {
                    if a.class == b.class {
                        union(&mut self.parent, i as u32, j as u32);
                    }
                    if a.x_end <= b.x_end {
                        i += 1;
                    } else {
                        j += 1;
                    }
                }
            }
        }
    }

    /// Phase 3: the statistics of every region, keeping those of at least
    /// `min_area_px` pixels as [`blobs`](Self::blobs).
    pub fn extract(&mut self, min_area_px: u32) {
        self.region.clear();
        self.moments.clear();
        for (k, run) in self.runs.iter().enumerate() {
            // Parents precede children and are resolved already: the parent's parent
            // is the root.
            let parent = self.parent.get(k).copied().unwrap_or(k as u32) as usize;
            let root = self.parent.get(parent).copied().unwrap_or(parent as u32) as usize;
            if let Some(slot) = self.parent.get_mut(k) {
                *slot = root as u32;
            }
            let region = if root == k {
                let y = u32::from(run.y);
                self.moments
                    .push((run.class, Moments::new(u32::from(run.x_start), y)));
                self.moments.len() - 1
            } else {
                self.region.get(root).copied().unwrap_or(0) as usize
            };
            self.region.push(region as u32);
            if let Some((_, moments)) = self.moments.get_mut(region) {
                moments.add_span(
                    u32::from(run.y),
                    u32::from(run.x_start),
                    u32::from(run.x_end),
                );
            }
        }
        self.blobs.clear();
        self.blobs.extend(
            self.moments
                .iter()
                .filter(|(_, m)| m.area() >= u64::from(min_area_px))
                .map(|(class, m)| m.blob(*class)),
        );
        self.blobs.sort_unstable_by(blob_order);
        let mut start = 0;
        for (c, class) in ColorClass::ALL.into_iter().enumerate() {
            self.class_starts[c] = start;
            start += self.blobs[start..]
                .iter()
                .take_while(|b| b.class == class)
                .count();
        }
        self.class_starts[ColorClass::COUNT] = start;
    }

    /// All three phases on an already classified image (see
    /// [`encode_labels`](Self::encode_labels)).
    pub fn segment_labels(
        &mut self,
        labels: &[ColorClass],
        width: usize,
        height: usize,
        min_area_px: u32,
    ) -> Result<&[Blob], VisionError> {
        self.encode_labels(labels, width, height)?;
        self.connect();
        self.extract(min_area_px);
        Ok(&self.blobs)
    }

    /// All three phases on a camera frame.
    pub fn segment_frame(
        &mut self,
        frame: &CameraFrame,
        table: &ColorTable,
        min_area_px: u32,
    ) -> Result<&[Blob], VisionError> {
        self.encode_frame(frame, table)?;
        self.connect();
        self.extract(min_area_px);
        Ok(&self.blobs)
    }

    /// The runs of the last image encoded, row by row, left to right.
    pub fn runs(&self) -> &[Run] {
        &self.runs
    }

    /// The blobs of the last [`extract`](Self::extract), in [`blob_order`].
    pub fn blobs(&self) -> &[Blob] {
        &self.blobs
    }

    /// The blobs of one class, largest first.
    pub fn blobs_of(&self, class: ColorClass) -> &[Blob] {
        let c = class as usize;
        self.blobs
            .get(self.class_starts[c]..self.class_starts[c + 1])
            .unwrap_or_default()
    }
}

/// Appends the runs of one row of classes (background runs are not stored).
#[inline(always)]
fn encode_row(runs: &mut Vec<Run>, y: u16, classes: impl Iterator<Item = u8>) {
    let mut current = BACKGROUND;
    let mut start = 0u16;
    let mut x = 0u16;
    for class in classes {
        if class != current {
            if current != BACKGROUND {
                push_run(runs, y, start, x, current);
            }
            current = class;
            start = x;
        }
        x = x.wrapping_add(1);
    }
    if current != BACKGROUND {
        push_run(runs, y, start, x, current);
    }
}

#[cold]
#[inline(never)]
fn push_run(runs: &mut Vec<Run>, y: u16, x_start: u16, x_end: u16, class: u8) {
    runs.push(Run {
        y,
        x_start,
        x_end,
        class: ColorClass::from_index(class).unwrap_or_default(),
    });
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    loop {
        let p = parent[x as usize];
        if p == x {
            return x;
        }
        let grand = parent[p as usize];
        parent[x as usize] = grand;
        x = grand;
    }
}

fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        parent[ra.max(rb) as usize] = ra.min(rb);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ColorClass::{Background as B, Green as G, Pink as P};

    fn segment(labels: &[ColorClass], width: usize, min_area: u32) -> Vec<Blob> {
        let height = labels.len() / width;
        let mut detector = BlobDetector::new();
        detector
            .segment_labels(labels, width, height, min_area)
            .expect("valid image")
            .to_vec()
    }

    #[test]
    fn a_u_shape_is_one_blob() {
        #[rustfmt::skip]
        let labels = [
            G, B, G,
            G, B, G,
            G, G, G,
        ];
        let blobs = segment(&labels, 3, 1);
        assert_eq!(blobs.len(), 1);
        let blob = blobs[0];
        assert_eq!(blob.area_px, 7);
        assert_eq!(
            blob.bbox,
            BoundingBox {
                x_min: 0,
                y_min: 0,
                x_max: 2,
                y_max: 2
            }
        );
        assert!((blob.centroid_px.x - 1.5).abs() < 1e-12);
        assert!((blob.centroid_px.y - (0.5 * 2.0 + 1.5 * 2.0 + 2.5 * 3.0) / 7.0).abs() < 1e-12);
    }

    #[test]
    fn diagonal_neighbours_and_other_classes_stay_apart() {
        #[rustfmt::skip]
        let labels = [
            G, B, P,
            B, G, P,
        ];
        let blobs = segment(&labels, 3, 1);
        assert_eq!(blobs.len(), 3);
        assert_eq!(blobs.iter().filter(|b| b.class == G).count(), 2);
        let mut detector = BlobDetector::new();
        detector.segment_labels(&labels, 3, 2, 1).expect("valid");
        assert_eq!(detector.blobs_of(P).len(), 1);
        assert_eq!(detector.blobs_of(P)[0].area_px, 2);
        assert_eq!(detector.blobs_of(ColorClass::Orange).len(), 0);
        assert_eq!(segment(&labels, 3, 2).len(), 1);
    }

    #[test]
    fn bad_label_images_are_errors() {
        let mut detector = BlobDetector::new();
        assert!(detector.encode_labels(&[G; 6], 4, 2).is_err());
        assert!(detector.encode_labels(&[], 0, 0).is_err());
        assert!(detector.encode_labels(&[G; 3], 3, 1).is_ok());
    }
}
