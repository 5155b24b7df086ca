//! Run-length encoding with union-find (paper section 3.2) against a flood fill, on
//! random images and on shapes chosen to trip up row-by-row merging: every blob must
//! come out the same, with the same area, bounding box and centroid.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use vision::reference::flood_fill_blobs;
use vision::{BlobDetector, ColorClass};

use ColorClass::{Background as B, Green as G, Pink as P};

/// A class image.
struct Image {
    width: usize,
    height: usize,
    labels: Vec<ColorClass>,
}

impl Image {
    fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            labels: vec![B; width * height],
        }
    }

    fn set(&mut self, x: usize, y: usize, class: ColorClass) {
        if x < self.width && y < self.height {
            self.labels[y * self.width + x] = class;
        }
    }

    fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> ColorClass) -> Self {
        let mut image = Self::new(width, height);
        for y in 0..height {
            for x in 0..width {
                image.set(x, y, f(x, y));
            }
        }
        image
    }
}

/// Both labellings agree on `image` at several minimum areas; returns the blob count
/// at minimum area 1.
fn agree(name: &str, image: &Image, detector: &mut BlobDetector) -> usize {
    let mut count = 0;
    for min_area in [1, 2, 5] {
        let expected = flood_fill_blobs(&image.labels, image.width, image.height, min_area)
            .expect("valid image");
        let got = detector
            .segment_labels(&image.labels, image.width, image.height, min_area)
            .expect("valid image")
            .to_vec();
        assert_eq!(got.len(), expected.len(), "{name}, min area {min_area}");
        for (g, e) in got.iter().zip(&expected) {
            assert_eq!(g, e, "{name}, min area {min_area}");
        }
        let total: u32 = got.iter().map(|b| b.area_px).sum();
        assert!(total as usize <= image.labels.len());
        for class in ColorClass::ALL {
            assert!(detector.blobs_of(class).iter().all(|b| b.class == class));
        }
        if min_area == 1 {
            count = got.len();
        }
    }
    count
}

#[test]
fn random_images_of_every_density() {
    let mut rng = Pcg64Mcg::seed_from_u64(7);
    let mut detector = BlobDetector::new();
    for round in 0..200 {
        let width = rng.random_range(1..60);
        let height = rng.random_range(1..60);
        let density: f64 = rng.random_range(0.0..1.0);
        let classes = rng.random_range(1..=6);
        let image = Image::from_fn(width, height, |_, _| B);
        let labels = image
            .labels
            .iter()
            .map(|_| {
                if rng.random::<f64>() < density {
                    ColorClass::ALL[rng.random_range(0..classes)]
                } else {
                    B
                }
            })
            .collect();
        let image = Image { labels, ..image };
        agree(&format!("random round {round}"), &image, &mut detector);
    }
}

#[test]
fn random_full_size_frame() {
    let mut rng = Pcg64Mcg::seed_from_u64(8);
    let (width, height) = (1280, 1024);
    // Blocky noise: runs of a few pixels, so rows merge in long chains.
    let labels = (0..width * height)
        .map(|i| {
            let (x, y) = (i % width / 3, i / width / 2);
            let h = (x as u64).wrapping_mul(0x9e37_79b9) ^ (y as u64).wrapping_mul(0x85eb_ca6b);
            if (h ^ rng.random_range(0..2)).is_multiple_of(3) {
                G
            } else {
                B
            }
        })
        .collect();
    let image = Image {
        width,
        height,
        labels,
    };
    let count = agree("full frame", &image, &mut BlobDetector::new());
    assert!(count > 1000, "{count}");
}

#[test]
fn u_shapes_join_at_the_bottom_and_the_top() {
    let mut detector = BlobDetector::new();
    // U: two arms that meet only in the last row.
    let u = Image::from_fn(9, 7, |x, y| {
        if (x == 1 || x == 7) && y < 6 || (1..=7).contains(&x) && y == 6 {
            G
        } else {
            B
        }
    });
    assert_eq!(agree("U", &u, &mut detector), 1);
    // An upside-down U, and nested Us of two classes.
    let n = Image::from_fn(9, 7, |x, y| u.labels[(6 - y) * 9 + x]);
    assert_eq!(agree("n", &n, &mut detector), 1);
    let nested = Image::from_fn(15, 12, |x, y| {
        let ring = x.min(14 - x).min(12 - y);
        if y < 1 {
            B
        } else if ring % 2 == 0 {
            if ring % 4 == 0 { G } else { P }
        } else {
            B
        }
    });
    agree("nested", &nested, &mut detector);
    // A comb: many teeth joined by a spine in the last row, so each merge joins
    // long-separate trees.
    let comb = Image::from_fn(64, 20, |x, y| if x % 2 == 0 || y == 19 { G } else { B });
    assert_eq!(agree("comb", &comb, &mut detector), 1);
    let upside_down = Image::from_fn(64, 20, |x, y| if x % 2 == 0 || y == 0 { G } else { B });
    assert_eq!(agree("upside-down comb", &upside_down, &mut detector), 1);
    // A W: three arms joined in two places.
    let w = Image::from_fn(11, 5, |x, y| {
        if x % 5 == 0 || y == 4 && x <= 5 || y == 0 && (5..=10).contains(&x) {
            P
        } else {
            B
        }
    });
    assert_eq!(agree("W", &w, &mut detector), 1);
}

#[test]
fn spirals_are_one_blob() {
    let size = 41;
    let mut image = Image::new(size, size);
    // A square spiral walked inward with a one-pixel gap between its turns.
    let (mut x, mut y) = (0i64, 0i64);
    let (mut dx, mut dy) = (1i64, 0i64);
    let (mut lo, mut hi) = (0i64, size as i64 - 1);
    let mut top = 0i64;
    loop {
        image.set(x as usize, y as usize, G);
        let (nx, ny) = (x + dx, y + dy);
        let turn = match (dx, dy) {
            (1, 0) => nx > hi,
            (0, 1) => ny > hi,
            (-1, 0) => nx < lo,
            _ => ny < top + 2,
        };
        if turn {
            match (dx, dy) {
                (1, 0) => (dx, dy) = (0, 1),
                (0, 1) => (dx, dy) = (-1, 0),
                (-1, 0) => {
                    (dx, dy) = (0, -1);
                }
                _ => {
                    (dx, dy) = (1, 0);
                    top += 2;
                    lo += 2;
                    hi -= 2;
                }
            }
            if hi - lo < 2 {
                break;
            }
            continue;
        }
        (x, y) = (nx, ny);
    }
    let area = image.labels.iter().filter(|&&c| c == G).count();
    assert!(area > size * size / 3, "a spiral of {area} pixels");
    assert_eq!(agree("spiral", &image, &mut BlobDetector::new()), 1);
    // Two interleaved spirals of different classes stay two (or more) blobs.
    let two = Image::from_fn(size, size, |x, y| match image.labels[y * size + x] {
        G => G,
        _ if x > 0 && y > 0 && x < size - 1 && y < size - 1 => P,
        _ => B,
    });
    agree("two spirals", &two, &mut BlobDetector::new());
}

#[test]
fn lines_checkerboards_and_edges() {
    let mut detector = BlobDetector::new();
    let one_row = Image::from_fn(100, 1, |x, _| if x % 7 < 5 { G } else { B });
    assert_eq!(agree("one row", &one_row, &mut detector), 15);
    let one_column = Image::from_fn(1, 100, |_, y| if y % 7 < 5 { P } else { B });
    assert_eq!(agree("one column", &one_column, &mut detector), 15);
    let vertical = Image::from_fn(40, 30, |x, _| if x % 2 == 0 { G } else { B });
    assert_eq!(agree("vertical lines", &vertical, &mut detector), 20);
    let horizontal = Image::from_fn(30, 40, |_, y| if y % 2 == 0 { G } else { B });
    assert_eq!(agree("horizontal lines", &horizontal, &mut detector), 20);
    let diagonal = Image::from_fn(30, 30, |x, y| if x == y || x + 1 == y { G } else { B });
    assert_eq!(agree("staircase", &diagonal, &mut detector), 1);
    let thin_diagonal = Image::from_fn(30, 30, |x, y| if x == y { G } else { B });
    assert_eq!(agree("diagonal", &thin_diagonal, &mut detector), 30);
    let checker = Image::from_fn(33, 17, |x, y| if (x + y) % 2 == 0 { G } else { B });
    assert_eq!(
        agree("checkerboard", &checker, &mut detector),
        33 * 17 / 2 + 1
    );
    let two_class = Image::from_fn(33, 17, |x, y| if (x + y) % 2 == 0 { G } else { P });
    assert_eq!(
        agree("two-class checkerboard", &two_class, &mut detector),
        33 * 17
    );
    let full = Image::from_fn(50, 20, |_, _| P);
    assert_eq!(agree("full", &full, &mut detector), 1);
    let empty = Image::new(50, 20);
    assert_eq!(agree("empty", &empty, &mut detector), 0);
    let frame = Image::from_fn(20, 10, |x, y| {
        if x == 0 || y == 0 || x == 19 || y == 9 {
            G
        } else {
            B
        }
    });
    assert_eq!(agree("border", &frame, &mut detector), 1);
    let corners = Image::from_fn(20, 10, |x, y| {
        if !(3..=16).contains(&x) && !(2..=7).contains(&y) {
            P
        } else {
            B
        }
    });
    assert_eq!(agree("corners", &corners, &mut detector), 4);
    let single = Image::from_fn(1, 1, |_, _| G);
    assert_eq!(agree("one pixel", &single, &mut detector), 1);
}

#[test]
fn statistics_of_a_known_blob() {
    // A 3 x 2 rectangle at (4, 5) in a 10 x 10 image.
    let image = Image::from_fn(10, 10, |x, y| {
        if (4..7).contains(&x) && (5..7).contains(&y) {
            G
        } else {
            B
        }
    });
    let mut detector = BlobDetector::new();
    let blobs = detector
        .segment_labels(&image.labels, 10, 10, 1)
        .expect("valid");
    assert_eq!(blobs.len(), 1);
    let blob = blobs[0];
    assert_eq!(blob.area_px, 6);
    assert_eq!((blob.bbox.x_min, blob.bbox.x_max), (4, 6));
    assert_eq!((blob.bbox.y_min, blob.bbox.y_max), (5, 6));
    assert_eq!((blob.centroid_px.x, blob.centroid_px.y), (5.5, 6.0));
}
