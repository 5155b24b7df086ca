//! The moving things, as the camera sees them at one instant: a robot's body with its
//! dots, and the ball. Drawing touches only the pixels around each one.

use field::camera::CameraModel;
use nalgebra::{Point2, Point3, Rotation2, Vector2};
use patterns::DotLayout;
use robot_model::RobotModel;

use crate::light::to_u8;
use crate::raster::{Bounds, DiscHull, coverage};

/// Something drawn over the image by coverage.
pub(crate) trait Sprite {
    /// Smallest and largest pixel coordinates it can cover.
    fn extent(&self) -> (Point2<f64>, Point2<f64>);
    /// The colour (0..255 a channel, unrounded) at `pixel` over the colour `under`.
    fn shade(&self, pixel: Point2<f64>, under: [f64; 3]) -> [f64; 3];
}

/// `from` moved toward `to` by `amount` (0..1).
fn mix(from: [f64; 3], to: [f64; 3], amount: f64) -> [f64; 3] {
    std::array::from_fn(|c| from[c] + (to[c] - from[c]) * amount)
}

/// Draws the mean of `instants` (one object at several moments of the exposure, or
/// one) over the RGB8 image `pixels` of `width` x `height`.
pub(crate) fn draw<S: Sprite>(pixels: &mut [u8], width: usize, height: usize, instants: &[S]) {
    let Some((min, max)) = instants.iter().map(Sprite::extent).reduce(|a, b| {
        (
            Point2::new(a.0.x.min(b.0.x), a.0.y.min(b.0.y)),
            Point2::new(a.1.x.max(b.1.x), a.1.y.max(b.1.y)),
        )
    }) else {
        return;
    };
    let bounds = Bounds::around(min, max, width, height);
    let share = 1.0 / instants.len() as f64;
    for y in bounds.y0..bounds.y1 {
        let row = &mut pixels[3 * y * width..3 * (y + 1) * width];
        for x in bounds.x0..bounds.x1 {
            let rgb = &mut row[3 * x..3 * x + 3];
            let under = [rgb[0], rgb[1], rgb[2]].map(f64::from);
            let pixel = Point2::new(x as f64 + 0.5, y as f64 + 0.5);
            let mut sum = [0.0; 3];
            for instant in instants {
                let color = instant.shade(pixel, under);
                for c in 0..3 {
                    sum[c] += color[c];
                }
            }
            for c in 0..3 {
                rgb[c] = to_u8(sum[c] * share);
            }
        }
    }
}

/// Colours of a robot's parts: body, centre dot, then the four dots in dot order.
pub(crate) type RobotColors = [[f64; 3]; 6];

/// A robot at one instant, in pixels: its body from foot to top (the hull of the two
/// outlines, cut by the flat front) and its five dots on the top.
pub(crate) struct RobotSprite {
    body: DiscHull,
    forward: Vector2<f64>,
    front_limit: f64,
    dots: [(Point2<f64>, f64); 5],
    colors: RobotColors,
}

impl RobotSprite {
    /// The robot `model` at `position` facing `heading`, with `layout`'s dots, as
    /// `camera` sees it; `None` if it is not below the lens.
    pub(crate) fn new(
        camera: &CameraModel,
        model: &RobotModel,
        layout: &DotLayout,
        (position, heading): (Point2<f64>, f64),
        colors: RobotColors,
    ) -> Option<Self> {
        let at = |offset: Vector2<f64>, z: f64| {
            let point = position + offset;
            camera.project(Point3::new(point.x, point.y, z))
        };
        let (h, scale_foot) = (model.height, 1.0 / camera.metres_per_pixel(0.0));
        let scale_top = 1.0 / camera.metres_per_pixel(h);
        let foot = at(Vector2::zeros(), 0.0)?;
        let top = at(Vector2::zeros(), h)?;
        let rotation = Rotation2::new(heading);
        let forward = camera.image_direction(rotation * Vector2::x());
        let front_limit = (foot.coords.dot(&forward) + model.front_distance * scale_foot)
            .max(top.coords.dot(&forward) + model.front_distance * scale_top);
        let mm = |v: [f64; 2]| rotation * Vector2::new(v[0], v[1]) / 1000.0;
        let dot_radius = layout.dot_radius_mm / 1000.0 * scale_top;
        let mut dots = [(top, layout.center_radius_mm / 1000.0 * scale_top); 5];
        for (dot, center) in dots[1..].iter_mut().zip(layout.dots_mm) {
            *dot = (at(mm(center), h)?, dot_radius);
        }
        let body = DiscHull::new(
            (foot, model.hull_radius * scale_foot),
            (top, model.hull_radius * scale_top),
        );
        Some(Self {
            body,
            forward,
            front_limit,
            dots,
            colors,
        })
    }
}

impl Sprite for RobotSprite {
    fn extent(&self) -> (Point2<f64>, Point2<f64>) {
        self.body.extent()
    }

    #[inline]
    fn shade(&self, pixel: Point2<f64>, under: [f64; 3]) -> [f64; 3] {
        let front = pixel.coords.dot(&self.forward) - self.front_limit;
        if front >= 0.5 {
            return under;
        }
        let body = coverage(self.body.distance(pixel).max(front));
        if body == 0.0 {
            return under;
        }
        let mut color = mix(under, self.colors[0], body);
        for (&(center, radius), &dot_color) in self.dots.iter().zip(&self.colors[1..]) {
            // Most pixels are well clear of every dot: skip the square root.
            let squared = (pixel - center).norm_squared();
            if squared < (radius + 0.5) * (radius + 0.5) {
                color = mix(color, dot_color, coverage(squared.sqrt() - radius));
            }
        }
        color
    }
}

/// The ball at one instant: a sphere's outline, an ellipse drawn out away from the
/// image centre by `1 / cos` of the angle off the camera's axis.
pub(crate) struct BallSprite {
    center: Point2<f64>,
    radial: Vector2<f64>,
    cos: f64,
    radius: f64,
    color: [f64; 3],
}

impl BallSprite {
    /// A ball of `radius_m` centred on `center` as `camera` sees it; `None` if it is
    /// not below the lens.
    pub(crate) fn new(
        camera: &CameraModel,
        center: Point3<f64>,
        radius_m: f64,
        color: [f64; 3],
    ) -> Option<Self> {
        let image = camera.project(center)?;
        let principal = Point2::new(f64::from(camera.width), f64::from(camera.height)) / 2.0;
        let off_axis = image - principal;
        let tan = off_axis.norm() / camera.focal_length_px;
        Some(Self {
            center: image,
            radial: off_axis.try_normalize(1e-9).unwrap_or_else(Vector2::x),
            cos: 1.0 / (1.0 + tan * tan).sqrt(),
            radius: radius_m / camera.metres_per_pixel(center.z),
            color,
        })
    }
}

impl Sprite for BallSprite {
    fn extent(&self) -> (Point2<f64>, Point2<f64>) {
        let reach = Vector2::repeat(self.radius / self.cos);
        (self.center - reach, self.center + reach)
    }

    fn shade(&self, pixel: Point2<f64>, under: [f64; 3]) -> [f64; 3] {
        let offset = pixel - self.center;
        let along = offset.dot(&self.radial);
        let across = offset.x * self.radial.y - offset.y * self.radial.x;
        // The ellipse squeezed to a circle, and that circle's distance brought back to
        // pixels by the squeeze's gradient.
        let squeezed = (along * self.cos).hypot(across);
        let gradient = (along * self.cos * self.cos).hypot(across);
        let distance = if gradient > 1e-12 {
            (squeezed - self.radius) * squeezed / gradient
        } else {
            -self.radius
        };
        mix(under, self.color, coverage(distance))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use field::FieldConfig;

    #[test]
    fn balls_off_axis_stretch_away_from_the_centre() {
        let field = FieldConfig::default().field();
        let camera = &CameraModel::layout(&field, 1, 1280, 1024, 4.0)[0];
        let at_center = BallSprite::new(camera, Point3::new(0.0, 0.0, 0.0215), 0.0215, [0.0; 3])
            .expect("visible");
        assert!((at_center.cos - 1.0).abs() < 1e-12);
        let far = BallSprite::new(camera, Point3::new(4.0, 0.0, 0.0215), 0.0215, [0.0; 3])
            .expect("visible");
        // 4 m off axis from 3.9785 m up.
        let expected_cos = 3.9785 / (3.9785f64.powi(2) + 16.0).sqrt();
        assert!((far.cos - expected_cos).abs() < 1e-9);
        assert!((far.radial - Vector2::x()).norm() < 1e-12);
        // Just inside the stretched end of the outline, and just outside its side.
        let white = BallSprite {
            color: [255.0; 3],
            ..far
        };
        let radius = white.radius;
        let end = white.center + Vector2::new(radius / white.cos - 0.7, 0.0);
        let side = white.center + Vector2::new(0.0, radius + 0.7);
        assert_eq!(white.shade(end, [0.0; 3]), [255.0; 3]);
        assert_eq!(white.shade(side, [0.0; 3]), [0.0; 3]);
    }
}
