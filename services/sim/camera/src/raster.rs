//! Shapes in pixel coordinates and their per-pixel coverage. A camera looking straight
//! down maps every horizontal plane onto the image by a similarity, so circles stay
//! circles and distances scale by one factor: shapes are projected once and measured in
//! pixels.
//!
//! Coverage is the share of a pixel inside a shape, estimated at the pixel centre from
//! the distance to the edge: edges ramp over one pixel, so sub-pixel positions show.

use field::camera::CameraModel;
use field::{Field, Side};
use nalgebra::{Point2, Point3, Vector2};

/// Coverage of a pixel whose centre is `signed_distance` pixels outside a shape's edge
/// (negative inside): a one-pixel ramp.
pub(crate) fn coverage(signed_distance: f64) -> f64 {
    (0.5 - signed_distance).clamp(0.0, 1.0)
}

/// Coverage of a pixel whose centre is `distance` pixels from the centre line of a band
/// `half_width` pixels wide each side: the overlap of the pixel's one-pixel span across
/// the band with the band, exact for straight bands of any width.
pub(crate) fn band_coverage(distance: f64, half_width: f64) -> f64 {
    ((distance + 0.5).min(half_width) - (distance - 0.5).max(-half_width)).clamp(0.0, 1.0)
}

/// Distance from `point` to the segment `a`-`b`.
pub(crate) fn segment_distance(point: Point2<f64>, a: Point2<f64>, b: Point2<f64>) -> f64 {
    let along = b - a;
    let t = ((point - a).dot(&along) / along.norm_squared().max(f64::EPSILON)).clamp(0.0, 1.0);
    (point - (a + along * t)).norm()
}

/// The convex hull of two discs: every disc swept between them, as a cylinder's
/// silhouette is. Measures signed distances, precomputing what does not depend on the
/// point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct DiscHull {
    a: Point2<f64>,
    radius_a: f64,
    b: Point2<f64>,
    radius_b: f64,
    /// Unit vector from `a` to `b`, and their distance; `None` if one disc holds the
    /// other.
    axis: Option<(Vector2<f64>, f64)>,
    /// Sine and cosine of the angle the tangent lines make with the axis.
    sin: f64,
    cos: f64,
}

impl DiscHull {
    /// The hull of the discs `(a, radius_a)` and `(b, radius_b)`.
    pub(crate) fn new(
        (a, radius_a): (Point2<f64>, f64),
        (b, radius_b): (Point2<f64>, f64),
    ) -> Self {
        let length = (b - a).norm();
        let nested = length <= (radius_a - radius_b).abs() + 1e-9;
        let sin = if nested {
            0.0
        } else {
            (radius_a - radius_b) / length
        };
        Self {
            a,
            radius_a,
            b,
            radius_b,
            axis: (!nested).then(|| ((b - a) / length, length)),
            sin,
            cos: (1.0 - sin * sin).sqrt(),
        }
    }

    /// Signed distance from `point` to the hull's edge, pixels (negative inside).
    #[inline]
    pub(crate) fn distance(&self, point: Point2<f64>) -> f64 {
        let to_a = || (point - self.a).norm() - self.radius_a;
        let to_b = || (point - self.b).norm() - self.radius_b;
        let Some((direction, length)) = self.axis else {
            return to_a().min(to_b());
        };
        let relative = point - self.a;
        let along = relative.dot(&direction);
        let across = (relative.x * direction.y - relative.y * direction.x).abs();
        let projection = self.cos * along - self.sin * across;
        if projection < 0.0 {
            to_a()
        } else if projection > self.cos * length {
            to_b()
        } else {
            self.cos * across + self.sin * along - self.radius_a
        }
    }

    /// Smallest and largest coordinates inside.
    pub(crate) fn extent(&self) -> (Point2<f64>, Point2<f64>) {
        let (a, ra, b, rb) = (self.a, self.radius_a, self.b, self.radius_b);
        (
            Point2::new((a.x - ra).min(b.x - rb), (a.y - ra).min(b.y - rb)),
            Point2::new((a.x + ra).max(b.x + rb), (a.y + ra).max(b.y + rb)),
        )
    }
}

/// Distance from `point` to the filled convex quadrilateral `corners` (in order, either
/// way round); 0 inside.
fn quad_distance(point: Point2<f64>, corners: [Point2<f64>; 4]) -> f64 {
    let edges = [0, 1, 2, 3].map(|i| (corners[i], corners[(i + 1) % 4]));
    let sides = edges.map(|(a, b)| {
        let (edge, to) = (b - a, point - a);
        edge.x * to.y - edge.y * to.x
    });
    if sides.iter().all(|&s| s >= 0.0) || sides.iter().all(|&s| s <= 0.0) {
        return 0.0;
    }
    edges
        .iter()
        .map(|&(a, b)| segment_distance(point, a, b))
        .fold(f64::INFINITY, f64::min)
}

/// A pixel rectangle `[x0, x1) x [y0, y1)`, inside the image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Bounds {
    pub x0: usize,
    pub x1: usize,
    pub y0: usize,
    pub y1: usize,
}

impl Bounds {
    /// The pixels touching `[min, max]` grown by one pixel, clipped to the image.
    pub(crate) fn around(min: Point2<f64>, max: Point2<f64>, width: usize, height: usize) -> Self {
        // Float-to-int casts saturate, so far-off shapes give empty bounds.
        let clip = |value: f64, limit: usize| (value.max(0.0) as usize).min(limit);
        Self {
            x0: clip(min.x.floor() - 1.0, width),
            x1: clip(max.x.ceil() + 1.0, width),
            y0: clip(min.y.floor() - 1.0, height),
            y1: clip(max.y.ceil() + 1.0, height),
        }
    }
}

/// A field marking or wall, projected.
enum Shape {
    /// A straight band around a segment.
    Band {
        a: Point2<f64>,
        b: Point2<f64>,
        half_width: f64,
    },
    /// A band around a circle.
    Ring {
        center: Point2<f64>,
        radius: f64,
        half_width: f64,
    },
    /// A band around a filled quadrilateral: a wall swept from its foot to its top.
    Slab {
        corners: [Point2<f64>; 4],
        half_width: f64,
    },
}

impl Shape {
    fn coverage(&self, pixel: Point2<f64>) -> f64 {
        match *self {
            Self::Band { a, b, half_width } => {
                band_coverage(segment_distance(pixel, a, b), half_width)
            }
            Self::Ring {
                center,
                radius,
                half_width,
            } => band_coverage(((pixel - center).norm() - radius).abs(), half_width),
            Self::Slab {
                corners,
                half_width,
            } => band_coverage(quad_distance(pixel, corners), half_width),
        }
    }

    fn extent(&self) -> (Point2<f64>, Point2<f64>) {
        let (points, grow): (&[Point2<f64>], f64) = match self {
            Self::Band { a, b, half_width } => (&[*a, *b][..], *half_width),
            Self::Ring {
                center,
                radius,
                half_width,
            } => (&[*center][..], radius + half_width),
            Self::Slab {
                corners,
                half_width,
            } => (&corners[..], *half_width),
        };
        let grow = Vector2::repeat(grow);
        let min = points
            .iter()
            .fold(Point2::new(f64::INFINITY, f64::INFINITY), |m, p| {
                Point2::new(m.x.min(p.x), m.y.min(p.y))
            });
        let max = points
            .iter()
            .fold(Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY), |m, p| {
                Point2::new(m.x.max(p.x), m.y.max(p.y))
            });
        (min - grow, max + grow)
    }

    /// Raises `cover` (row-major, `width` a row) to this shape's coverage.
    fn paint(&self, cover: &mut [f32], width: usize, height: usize) {
        let (min, max) = self.extent();
        let bounds = Bounds::around(min, max, width, height);
        for y in bounds.y0..bounds.y1 {
            for x in bounds.x0..bounds.x1 {
                let pixel = Point2::new(x as f64 + 0.5, y as f64 + 0.5);
                let value = self.coverage(pixel) as f32;
                let cell = &mut cover[y * width + x];
                *cell = cell.max(value);
            }
        }
    }
}

/// Per-pixel coverage of the field's lines and of the goals, row-major.
pub(crate) struct FieldCover {
    /// White field lines.
    pub lines: Vec<f32>,
    /// Goal walls, drawn over the lines.
    pub goals: Vec<f32>,
}

/// Projects `point` at height `z`; `None` at or above the lens.
fn project(camera: &CameraModel, point: Point2<f64>, z: f64) -> Option<Point2<f64>> {
    camera.project(Point3::new(point.x, point.y, z))
}

/// Rasterises the field markings (touch, goal, halfway and centre lines, the centre
/// circle, the defense areas' boundaries) and the goals' walls as `camera` sees them.
pub(crate) fn field_cover(field: &Field, camera: &CameraModel) -> FieldCover {
    let (width, height) = (camera.width as usize, camera.height as usize);
    let scale = 1.0 / camera.metres_per_pixel(0.0);
    let line_half_width = f64::from(field.size.line_thickness) / 2.0 * scale;
    let (l, w) = (field.half_length(), field.half_width());
    let depth = f64::from(field.size.defense_area_depth);
    let half_defense = f64::from(field.size.defense_area_width) / 2.0;
    let mut segments = vec![
        ((-l, -w), (l, -w)),
        ((-l, w), (l, w)),
        ((-l, -w), (-l, w)),
        ((l, -w), (l, w)),
        ((0.0, -w), (0.0, w)),
        ((-l, 0.0), (l, 0.0)),
    ];
    for s in [-1.0, 1.0] {
        let front = s * (l - depth);
        segments.push(((s * l, -half_defense), (front, -half_defense)));
        segments.push(((s * l, half_defense), (front, half_defense)));
        segments.push(((front, -half_defense), (front, half_defense)));
    }
    let mut lines: Vec<Shape> = segments
        .into_iter()
        .filter_map(|((ax, ay), (bx, by))| {
            Some(Shape::Band {
                a: project(camera, Point2::new(ax, ay), 0.0)?,
                b: project(camera, Point2::new(bx, by), 0.0)?,
                half_width: line_half_width,
            })
        })
        .collect();
    if let Some(center) = project(camera, Point2::origin(), 0.0) {
        lines.push(Shape::Ring {
            center,
            radius: f64::from(field.size.center_circle_radius) * scale,
            half_width: line_half_width,
        });
    }

    let wall_height = f64::from(field.size.goal_height);
    let wall_half_width =
        Field::WALL_THICKNESS / 2.0 * (scale + 1.0 / camera.metres_per_pixel(wall_height)) / 2.0;
    let goals: Vec<Shape> = [Side::Negative, Side::Positive]
        .into_iter()
        .flat_map(|side| field.goal_walls(side))
        .filter_map(|wall| {
            Some(Shape::Slab {
                corners: [
                    project(camera, wall.start, 0.0)?,
                    project(camera, wall.end, 0.0)?,
                    project(camera, wall.end, wall_height)?,
                    project(camera, wall.start, wall_height)?,
                ],
                half_width: wall_half_width,
            })
        })
        .collect();

    let paint = |shapes: &[Shape]| {
        let mut cover = vec![0.0f32; width * height];
        for shape in shapes {
            shape.paint(&mut cover, width, height);
        }
        cover
    };
    FieldCover {
        lines: paint(&lines),
        goals: paint(&goals),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_cover_their_width() {
        // A 1.23 px line centred on a pixel centre, and on a pixel edge.
        assert_eq!(band_coverage(0.0, 0.615), 1.0);
        assert!((band_coverage(1.0, 0.615) - 0.115).abs() < 1e-12);
        assert!((band_coverage(0.5, 0.615) - 0.615).abs() < 1e-12);
        // A thin line spreads its width.
        assert!((band_coverage(0.0, 0.2) - 0.4).abs() < 1e-12);
        assert_eq!(band_coverage(2.0, 0.615), 0.0);
    }

    #[test]
    fn disc_hull_is_exact_on_its_parts() {
        let a = (Point2::new(0.0, 0.0), 10.0);
        let b = (Point2::new(20.0, 0.0), 11.0);
        let d = |x, y| DiscHull::new(a, b).distance(Point2::new(x, y));
        assert!((d(-12.0, 0.0) - 2.0).abs() < 1e-9);
        assert!((d(33.0, 0.0) - 2.0).abs() < 1e-9);
        assert!((d(0.0, 0.0) + 10.0).abs() < 1e-9);
        // Halfway along, the edge is near radius 10.5.
        assert!(d(10.0, 10.4) < 0.0 && d(10.0, 10.6) > 0.0);
        // Concentric: the larger disc.
        let nested = DiscHull::new(a, (a.0, 11.0));
        assert!((nested.distance(Point2::new(12.0, 0.0)) - 1.0).abs() < 1e-9);
    }

    #[test]
    fn quads_are_filled() {
        let square =
            [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)].map(|(x, y)| Point2::new(x, y));
        assert_eq!(quad_distance(Point2::new(2.0, 2.0), square), 0.0);
        let mut reversed = square;
        reversed.reverse();
        assert_eq!(quad_distance(Point2::new(1.0, 3.0), reversed), 0.0);
        assert!((quad_distance(Point2::new(6.0, 2.0), square) - 2.0).abs() < 1e-12);
    }
}
