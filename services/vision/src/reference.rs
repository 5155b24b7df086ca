//! A straightforward blob labelling to check the fast one against: flood fill from
//! every unvisited pixel of a colour of interest, 4-connectivity, statistics summed
//! pixel by pixel. Slow and obviously right.

use color_samples::ColorClass;
use std::collections::VecDeque;

use crate::blobs::{Blob, Moments, blob_order};
use crate::error::VisionError;

/// The blobs of at least `min_area_px` pixels in the `width` x `height` class image
/// `labels` (row by row), in [`blob_order`].
pub fn flood_fill_blobs(
    labels: &[ColorClass],
    width: usize,
    height: usize,
    min_area_px: u32,
) -> Result<Vec<Blob>, VisionError> {
    if width == 0 || height == 0 || width > usize::from(u16::MAX) || height > usize::from(u16::MAX)
    {
        return Err(VisionError::LabelImageSize { width, height });
    }
    if width.checked_mul(height) != Some(labels.len()) {
        return Err(VisionError::LabelImageLength {
            width,
            height,
            len: labels.len(),
        });
    }
    let mut visited = vec![false; labels.len()];
    let mut queue = VecDeque::new();
    let mut blobs = Vec::new();
    for start in 0..labels.len() {
        let class = labels[start];
        if visited[start] || class == ColorClass::Background {
            continue;
        }
        let (x0, y0) = ((start % width) as u32, (start / width) as u32);
        let mut moments = Moments::new(x0, y0);
        visited[start] = true;
        queue.push_back(start);
        while let Some(i) = queue.pop_front() {
            let (x, y) = (i % width, i / width);
            moments.add_span(y as u32, x as u32, x as u32 + 1);
            let neighbours = [
                (x > 0).then(|| i - 1),
                (x + 1 < width).then(|| i + 1),
                (y > 0).then(|| i - width),
                (y + 1 < height).then(|| i + width),
            ];
            for n in neighbours.into_iter().flatten() {
                if !visited[n] && labels[n] == class {
                    visited[n] = true;
                    queue.push_back(n);
                }
            }
        }
        if moments.area() >= u64::from(min_area_px) {
            blobs.push(moments.blob(class));
        }
    }
    blobs.sort_by(blob_order);
    Ok(blobs)
}
