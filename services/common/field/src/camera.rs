//! The ceiling camera: a pinhole looking straight down from a known height. The
//! simulator renders with it and vision maps pixels back onto the field with it, so
//! both agree on where every pixel lies.
//!
//! Pixel `(u, v)` has `u` to the right and `v` down, pixel `(i, j)` covers
//! `[i, i + 1) x [j, j + 1)`; the principal point is the image centre. With `yaw` 0 the
//! image's right is field +x and its up is field +y.

use ipc_types::CameraCalibration;
use nalgebra::{Point2, Point3, Vector2};
use serde::{Deserialize, Serialize};

use crate::Field;

/// One ceiling camera.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraModel {
    /// Camera id, as in detections.
    pub camera_id: u32,
    /// Position of the lens above the field, m (x, y, height).
    pub position: [f64; 3],
    /// Angle from field +x to the image's right, counter-clockwise, rad.
    pub yaw: f64,
    /// Focal length, pixels.
    pub focal_length_px: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl CameraModel {
    /// Cameras over `field` at `height_m`, for images of `width` x `height`: one over the
    /// whole field, or two (by option) each over a half, turned so that the half's
    /// width lies along the image's long side. The focal length makes the boundary walls
    /// just fit.
    pub fn layout(
        field: &Field,
        cameras: u32,
        width: u32,
        height: u32,
        height_m: f64,
    ) -> Vec<Self> {
        let (wall_x, wall_y) = field.wall_extent();
        let fit = |extent_u: f64, extent_v: f64| {
            (f64::from(width) * height_m / (2.0 * extent_u))
                .min(f64::from(height) * height_m / (2.0 * extent_v))
        };
        if cameras <= 1 {
            return vec![Self {
                camera_id: 0,
                position: [0.0, 0.0, height_m],
                yaw: 0.0,
                focal_length_px: fit(wall_x, wall_y),
                width,
                height,
            }];
        }
        // Each half plus a strip of overlap across the halfway line.
        let overlap = 0.3;
        let half_extent_x = (wall_x + overlap) / 2.0;
        [-1.0, 1.0]
            .iter()
            .enumerate()
            .map(|(id, sign)| Self {
                camera_id: id as u32,
                position: [sign * (wall_x - half_extent_x), 0.0, height_m],
                yaw: std::f64::consts::FRAC_PI_2,
                focal_length_px: fit(wall_y, half_extent_x),
                width,
                height,
            })
            .collect()
    }

    fn principal_point(&self) -> Point2<f64> {
        Point2::new(f64::from(self.width) / 2.0, f64::from(self.height) / 2.0)
    }

    /// Where the field point `point` (z up from the carpet) appears in the image, or
    /// `None` at or above the lens.
    pub fn project(&self, point: Point3<f64>) -> Option<Point2<f64>> {
        let depth = self.position[2] - point.z;
        if depth <= 0.0 {
            return None;
        }
        let (sin, cos) = self.yaw.sin_cos();
        let dx = point.x - self.position[0];
        let dy = point.y - self.position[1];
        let right = cos * dx + sin * dy;
        let up = -sin * dx + cos * dy;
        let scale = self.focal_length_px / depth;
        let center = self.principal_point();
        Some(Point2::new(center.x + right * scale, center.y - up * scale))
    }

    /// The field point at height `z` that appears at image point `pixel`.
    pub fn unproject(&self, pixel: Point2<f64>, z: f64) -> Point2<f64> {
        let depth = self.position[2] - z;
        let center = self.principal_point();
        let right = (pixel.x - center.x) * depth / self.focal_length_px;
        let up = (center.y - pixel.y) * depth / self.focal_length_px;
        let (sin, cos) = self.yaw.sin_cos();
        Point2::new(
            self.position[0] + cos * right - sin * up,
            self.position[1] + sin * right + cos * up,
        )
    }

    /// Metres one pixel spans at height `z`.
    pub fn metres_per_pixel(&self, z: f64) -> f64 {
        (self.position[2] - z) / self.focal_length_px
    }

    /// The image direction of field direction `direction` (unit length kept).
    pub fn image_direction(&self, direction: Vector2<f64>) -> Vector2<f64> {
        let (sin, cos) = self.yaw.sin_cos();
        Vector2::new(
            cos * direction.x + sin * direction.y,
            sin * direction.x - cos * direction.y,
        )
    }

    /// The calibration as published in `GeometryFrame`: camera z points down at the
    /// field; `rotation` is the world-to-camera quaternion (x, y, z, w).
    pub fn calibration(&self) -> CameraCalibration {
        // A half turn about x (camera z down) after the yaw about the world z.
        let (s, c) = (self.yaw / 2.0).sin_cos();
        let rotation = [c, s, 0.0, 0.0].map(|q: f64| q as f32);
        let center = self.principal_point();
        CameraCalibration {
            camera_id: self.camera_id,
            focal_length_px: self.focal_length_px as f32,
            principal_point_px: [center.x as f32, center.y as f32],
            distortion: 0.0,
            rotation,
            translation: [
                -self.position[0] as f32,
                self.position[1] as f32,
                self.position[2] as f32,
            ],
            position: self.position.map(|p| p as f32),
            image_width: self.width,
            image_height: self.height,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FieldConfig;

    #[test]
    fn one_camera_sees_the_whole_field_inside_the_walls() {
        let field = FieldConfig::default().field();
        let camera = &CameraModel::layout(&field, 1, 1280, 1024, 4.0)[0];
        let (wall_x, wall_y) = field.wall_extent();
        for corner in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let p = camera
                .project(Point3::new(corner.0 * wall_x, corner.1 * wall_y, 0.0))
                .expect("below the lens");
            assert!(
                (0.0..=1280.0).contains(&p.x) && (0.0..=1024.0).contains(&p.y),
                "{p}"
            );
        }
        // About 8 mm a pixel on the carpet of a 9 x 6 m field.
        assert!((camera.metres_per_pixel(0.0) - 0.008125).abs() < 1e-6);
    }

    #[test]
    fn field_axes_on_the_image() {
        let field = FieldConfig::default().field();
        let camera = &CameraModel::layout(&field, 1, 1280, 1024, 4.0)[0];
        let center = camera.project(Point3::origin()).expect("visible");
        assert_eq!(center, Point2::new(640.0, 512.0));
        let right = camera.project(Point3::new(1.0, 0.0, 0.0)).expect("visible");
        let up = camera.project(Point3::new(0.0, 1.0, 0.0)).expect("visible");
        assert!(right.x > center.x && (right.y - center.y).abs() < 1e-9);
        assert!(up.y < center.y && (up.x - center.x).abs() < 1e-9);
    }

    #[test]
    fn unproject_inverts_project_at_any_height() {
        let field = FieldConfig {
            division: crate::Division::A,
            ..FieldConfig::default()
        }
        .field();
        for camera in CameraModel::layout(&field, 2, 1280, 1024, 4.0) {
            for (x, y, z) in [(0.3, -2.0, 0.0), (-1.0, 4.0, 0.15), (2.5, 0.5, 0.0215)] {
                let x = x + camera.position[0];
                let pixel = camera.project(Point3::new(x, y, z)).expect("visible");
                let back = camera.unproject(pixel, z);
                assert!(
                    (back - Point2::new(x, y)).norm() < 1e-9,
                    "{back} vs {x},{y}"
                );
            }
        }
    }

    #[test]
    fn higher_things_look_bigger() {
        let field = FieldConfig::default().field();
        let camera = &CameraModel::layout(&field, 1, 1280, 1024, 4.0)[0];
        assert!(camera.metres_per_pixel(0.15) < camera.metres_per_pixel(0.0));
    }

    #[test]
    fn two_cameras_split_the_field() {
        let field = FieldConfig {
            division: crate::Division::A,
            ..FieldConfig::default()
        }
        .field();
        let cameras = CameraModel::layout(&field, 2, 1280, 1024, 4.0);
        assert_eq!(cameras.len(), 2);
        let (wall_x, wall_y) = field.wall_extent();
        for (camera, sign) in cameras.iter().zip([-1.0, 1.0]) {
            for corner in [
                (sign * wall_x, wall_y),
                (sign * wall_x, -wall_y),
                (0.0, wall_y),
            ] {
                let p = camera
                    .project(Point3::new(corner.0, corner.1, 0.0))
                    .expect("visible");
                assert!(
                    (-0.5..=1280.5).contains(&p.x) && (-0.5..=1024.5).contains(&p.y),
                    "camera {} misses {corner:?} at {p}",
                    camera.camera_id
                );
            }
        }
    }
}
