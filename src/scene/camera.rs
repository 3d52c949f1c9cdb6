//! The pinhole camera and its GPU-facing plain-data form.
//!
//! Convention (the GPU mirrors it exactly):
//! - `forward = normalize(target - eye)`, `right = normalize(cross(forward, up))`,
//!   `up' = cross(right, forward)` (right-handed, so `right` points to +x for the default
//!   camera looking down -z with +y up).
//! - Pixel `(x, y)`, row 0 at the top, is traced through its centre:
//!   `sx = (2(x+0.5)/W - 1) · tan(fov/2) · W/H`, `sy = (1 - 2(y+0.5)/H) · tan(fov/2)`,
//!   `direction = normalize(sx·right + sy·up' + forward)`, origin = eye.
//! - `fov` is the vertical field of view in degrees.

use glam::Vec3;

/// A pinhole camera: where it is, what it looks at, and the image it makes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Centre of projection.
    pub eye: Vec3,
    /// A point the camera looks at.
    pub target: Vec3,
    /// Approximate up direction; it need not be orthogonal to the view direction.
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_y_degrees: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// The orthonormal frame of a camera (see the module docs for the convention).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraBasis {
    /// Unit view direction.
    pub forward: Vec3,
    /// Unit vector to the image's right.
    pub right: Vec3,
    /// Unit vector to the image's top, orthogonal to `forward` and `right`.
    pub up: Vec3,
}

impl Camera {
    /// The largest magnitude of an eye or target coordinate: beyond it the camera's basis
    /// and the grids' projection overflow f32.
    pub const MAX_COORDINATE: f32 = 1e15;

    /// Why this camera cannot form a frame, if it cannot (eye on target, up parallel to the
    /// view direction, a field of view outside (0, 180), an empty image, a non-finite value,
    /// an eye or target beyond [`Camera::MAX_COORDINATE`]).
    pub fn problem(&self) -> Option<&'static str> {
        let finite = self.eye.is_finite()
            && self.target.is_finite()
            && self.up.is_finite()
            && self.fov_y_degrees.is_finite();
        if !finite {
            return Some("non-finite value");
        }
        if self.eye.abs().max(self.target.abs()).max_element() > Self::MAX_COORDINATE {
            return Some("eye and target coordinates must be at most 1e15 in magnitude");
        }
        let view = self.target - self.eye;
        // Relative to the eye's distance from the origin, squared like the lengths.
        let tolerance = 4.0 * f32::EPSILON;
        if view.length_squared() <= tolerance * tolerance * self.eye.length_squared().max(1e-12) {
            return Some("eye and target coincide");
        }
        if view.normalize().cross(self.up).length_squared() < 1e-12 {
            return Some("up is parallel to the view direction");
        }
        if !(self.fov_y_degrees > 0.0 && self.fov_y_degrees < 180.0) {
            return Some("vertical field of view must lie in (0, 180) degrees");
        }
        if self.width == 0 || self.height == 0 {
            return Some("image width and height must be positive");
        }
        None
    }

    /// The camera's orthonormal frame.
    pub fn basis(&self) -> CameraBasis {
        let forward = (self.target - self.eye).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        CameraBasis { forward, right, up }
    }

    /// `width / height`.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// The primary ray through the centre of pixel `(x, y)` (row 0 at the top):
    /// `(origin, unit direction)`.
    pub fn ray(&self, x: u32, y: u32) -> (Vec3, Vec3) {
        let basis = self.basis();
        let tan_half_fov = (self.fov_y_degrees.to_radians() * 0.5).tan();
        let sx = (2.0 * (x as f32 + 0.5) / self.width as f32 - 1.0) * tan_half_fov * self.aspect();
        let sy = (1.0 - 2.0 * (y as f32 + 0.5) / self.height as f32) * tan_half_fov;
        let direction = (sx * basis.right + sy * basis.up + basis.forward).normalize();
        (self.eye, direction)
    }

    /// The same camera rendering a `width` x `height` image.
    pub fn with_resolution(self, width: u32, height: u32) -> Self {
        Self {
            width,
            height,
            ..self
        }
    }

    /// The pinhole projection the camera grid is built for (its GPU uniform is
    /// `camera_grid::gpu::GpuProjection::uniform`).
    pub fn projection(
        &self,
    ) -> Result<crate::camera_grid::PinholeProjection, crate::camera_grid::ProjectionError> {
        let basis = self.basis();
        crate::camera_grid::PinholeProjection::new(
            self.eye,
            basis.forward,
            basis.right,
            basis.up,
            (self.fov_y_degrees.to_radians() * 0.5).tan(),
            self.width,
            self.height,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).abs().max_element() < 1e-5
    }

    fn looking_down_minus_z() -> Camera {
        Camera {
            eye: Vec3::new(0.0, 0.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_degrees: 90.0,
            width: 4,
            height: 2,
        }
    }

    #[test]
    fn basis_is_right_handed_with_right_along_plus_x() {
        let basis = looking_down_minus_z().basis();
        assert!(close(basis.forward, Vec3::NEG_Z));
        assert!(close(basis.right, Vec3::X));
        assert!(close(basis.up, Vec3::Y));
    }

    #[test]
    fn rays_match_hand_computed_directions() {
        // fov 90 => tan(fov/2) = 1; W/H = 2.
        let camera = looking_down_minus_z();
        // Pixel (0,0): sx = (2*0.5/4 - 1)*1*2 = -1.5, sy = 1 - 2*0.5/2 = 0.5.
        let (origin, dir) = camera.ray(0, 0);
        assert!(close(origin, Vec3::new(0.0, 0.0, 5.0)));
        assert!(close(dir, Vec3::new(-1.5, 0.5, -1.0).normalize()));
        // Pixel (3,1): sx = (2*3.5/4 - 1)*2 = 1.5, sy = 1 - 2*1.5/2 = -0.5.
        let (_, dir) = camera.ray(3, 1);
        assert!(close(dir, Vec3::new(1.5, -0.5, -1.0).normalize()));
        // Pixel (2,0): sx = (2*2.5/4 - 1)*2 = 0.5.
        let (_, dir) = camera.ray(2, 0);
        assert!(close(dir, Vec3::new(0.5, 0.5, -1.0).normalize()));
    }

    #[test]
    fn tilted_up_vector_is_orthogonalised() {
        // Looking along +x with a tilted up: up' must be +y exactly, right = forward x up.
        let camera = Camera {
            eye: Vec3::ZERO,
            target: Vec3::new(10.0, 0.0, 0.0),
            up: Vec3::new(1.0, 1.0, 0.0),
            fov_y_degrees: 60.0,
            width: 1,
            height: 1,
        };
        let basis = camera.basis();
        assert!(close(basis.right, Vec3::Z));
        assert!(close(basis.up, Vec3::Y));
        // The single pixel's centre is the image centre: the ray is the view direction.
        assert!(close(camera.ray(0, 0).1, Vec3::X));
    }

    #[test]
    fn projection_carries_the_same_frame() {
        use crate::camera_grid::Projection;
        let camera = looking_down_minus_z();
        let projection = camera.projection().unwrap();
        assert!((projection.tan_half_fov_y() - 1.0).abs() < 1e-6);
        assert_eq!(projection.forward(), Vec3::NEG_Z);
        assert_eq!((projection.width(), projection.height()), (4, 2));
        for (x, y) in [(0, 0), (3, 1), (2, 0)] {
            assert!(
                close(projection.pixel_ray(x, y), camera.ray(x, y).1),
                "pixel {x},{y}"
            );
        }
    }

    #[test]
    fn degenerate_cameras_are_reported_not_panicked_on() {
        let mut camera = looking_down_minus_z();
        assert_eq!(camera.problem(), None);
        camera.up = Vec3::Z;
        assert!(camera.problem().is_some());
        camera = looking_down_minus_z();
        camera.target = camera.eye;
        assert!(camera.problem().is_some());
        camera = looking_down_minus_z();
        camera.fov_y_degrees = 180.0;
        assert!(camera.problem().is_some());
        camera = looking_down_minus_z();
        camera.target.x = 2e15;
        assert!(camera.problem().unwrap().contains("1e15"));
    }
}
