//! Projections that turn an eye (a camera or a point light) into a pixel grid.
//!
//! The grid builder is written against [`Projection`], so the same binning
//! serves the pinhole camera (primary rays) and the spherical projection of a
//! point light (shadow-ray grids).
//!
//! Screen coordinates are continuous pixels: pixel `(x, y)` covers
//! `[x, x + 1) × [y, y + 1)`, row 0 at the top, and its ray goes through the
//! centre `(x + 0.5, y + 0.5)`, so `project(eye + t·pixel_ray(x, y))` is that centre.

use crate::reference::intersect::{cross3, dot3};
use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI};

/// Errors from constructing a projection.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ProjectionError {
    /// Width or height is zero.
    #[error("image size {width}x{height} has no pixels")]
    EmptyImage {
        /// Image width in pixels.
        width: u32,
        /// Image height in pixels.
        height: u32,
    },
    /// The eye is not a finite point.
    #[error("eye position is not finite")]
    NonFiniteEye,
    /// A pinhole sub-window whose pixel coordinates f32 cannot hold exactly.
    #[error("sub-window at ({x}, {y}) of {width}x{height} pixels reaches past pixel 2^24")]
    SubWindowTooFar {
        /// Left column in the whole image.
        x: u32,
        /// Top row in the whole image.
        y: u32,
        /// Window width in pixels.
        width: u32,
        /// Window height in pixels.
        height: u32,
    },
    /// forward, right and up are not unit length and mutually perpendicular.
    #[error("forward, right and up must be orthonormal")]
    NonOrthonormalBasis,
    /// `tan(fov_y / 2)` is not a finite positive number.
    #[error("tan(fov_y / 2) = {0} is not finite and positive")]
    InvalidFieldOfView(f32),
    /// `look_at` got a target equal to the eye or an up hint parallel to the view.
    #[error("look_at needs a target away from the eye and an up hint not parallel to the view")]
    DegenerateLookAt,
    /// A spherical window is not an increasing range inside the sphere's angles.
    #[error("spherical window azimuth {azimuth:?}, elevation {elevation:?} is not within [-pi, pi] x [-pi/2, pi/2] with min < max")]
    InvalidWindow {
        /// Azimuth range, radians.
        azimuth: (f32, f32),
        /// Elevation range, radians.
        elevation: (f32, f32),
    },
}

/// A world point mapped to the screen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScreenPoint {
    /// Horizontal pixel coordinate (continuous; pixel centres at `x + 0.5`).
    pub x: f32,
    /// Vertical pixel coordinate, 0 at the top.
    pub y: f32,
    /// Depth: distance along the view axis (pinhole) or from the eye (spherical).
    pub depth: f32,
}

/// Screen rectangle and depth range that contain a triangle's visible part.
///
/// Not yet padded for rounding and not clamped to the screen; the grid
/// builder does both.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Smallest screen x of the visible part.
    pub x_min: f32,
    /// Largest screen x.
    pub x_max: f32,
    /// Smallest screen y.
    pub y_min: f32,
    /// Largest screen y.
    pub y_max: f32,
    /// Smallest depth (a lower bound is enough).
    pub depth_min: f32,
    /// Largest depth (an upper bound is enough).
    pub depth_max: f32,
}

/// Maps world space to a pixel grid around a single eye point.
pub trait Projection {
    /// The point every ray starts from (camera centre or light position).
    fn eye(&self) -> Vec3;
    /// Image width in pixels (non-zero).
    fn width(&self) -> u32;
    /// Image height in pixels (non-zero).
    fn height(&self) -> u32;
    /// Screen position and depth of a world point; `None` if it has no image
    /// (at or behind a pinhole eye, or at the eye of a spherical one).
    fn project(&self, p: Vec3) -> Option<ScreenPoint>;
    /// Unit direction of the ray through the centre of pixel `(x, y)`.
    fn pixel_ray(&self, x: u32, y: u32) -> Vec3;
    /// Depth gained per unit of ray parameter along `dir`, `dir` from
    /// [`Projection::pixel_ray`]; always positive.
    fn depth_per_unit_t(&self, dir: Vec3) -> f32;
    /// Screen rectangle and depth range of the part of `triangle` at depth
    /// `>= near_clip`, or `None` if no such part exists. Must contain the
    /// image of every such point (conservative), but may be larger.
    fn footprint(&self, triangle: &[Vec3; 3], near_clip: f32) -> Option<Footprint>;
}

/// Checks that `axes` are unit length and mutually perpendicular (to 1e-4).
fn is_orthonormal(axes: [Vec3; 3]) -> bool {
    const TOLERANCE: f32 = 1e-4;
    let unit = axes.iter().all(|a| (dot3(*a, *a) - 1.0).abs() < TOLERANCE);
    let perpendicular = (0..3).all(|i| dot3(axes[i], axes[(i + 1) % 3]).abs() < TOLERANCE);
    unit && perpendicular
}

fn check_image(width: u32, height: u32, eye: Vec3) -> Result<(), ProjectionError> {
    if width == 0 || height == 0 {
        return Err(ProjectionError::EmptyImage { width, height });
    }
    if !eye.is_finite() {
        return Err(ProjectionError::NonFiniteEye);
    }
    Ok(())
}

/// `v / |v|`, written out so the WGSL port matches it (rather than `normalize`).
fn unit(v: Vec3) -> Vec3 {
    v / dot3(v, v).sqrt()
}

/// A pinhole camera.
///
/// Pixel `(x, y)`'s ray: `sx = (2(x+0.5)/W - 1)·tan(fov/2)·W/H`,
/// `sy = (1 - 2(y+0.5)/H)·tan(fov/2)`, `dir = normalize(sx·right + sy·up + forward)`;
/// depth of a point is `dot(p - eye, forward)`.
///
/// A sub-window ([`PinholeProjection::sub_window`]) images only the pixels `[x0, x0 + w) x
/// [y0, y0 + h)` of that `W` x `H` image: its pixel `(x, y)` gets the ray of image pixel
/// `(x0 + x, y0 + y)`, bit for bit, and its screen coordinates are the image's minus
/// `(x0, y0)` (tiles of one camera).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinholeProjection {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    tan_half_fov_y: f32,
    width: u32,
    height: u32,
    /// `(x0, y0, W, H)`: where this image lies in the whole image, and that image's size.
    window: [u32; 4],
}

/// Pixel coordinates up to this are exact in f32 (so a sub-window's rays are the image's).
const EXACT_PIXEL_LIMIT: u64 = 1 << 24;

impl PinholeProjection {
    /// A camera at `eye` with orthonormal `forward`, `right`, `up` axes.
    pub fn new(
        eye: Vec3,
        forward: Vec3,
        right: Vec3,
        up: Vec3,
        tan_half_fov_y: f32,
        width: u32,
        height: u32,
    ) -> Result<Self, ProjectionError> {
        check_image(width, height, eye)?;
        if !is_orthonormal([forward, right, up]) {
            return Err(ProjectionError::NonOrthonormalBasis);
        }
        if !(tan_half_fov_y > 0.0 && tan_half_fov_y.is_finite()) {
            return Err(ProjectionError::InvalidFieldOfView(tan_half_fov_y));
        }
        Ok(PinholeProjection {
            eye,
            forward,
            right,
            up,
            tan_half_fov_y,
            width,
            height,
            window: [0, 0, width, height],
        })
    }

    /// The same camera imaging only the `width` x `height` pixels whose top left pixel is
    /// `(x, y)` of its whole image (see the type's docs); the window may reach past the
    /// image's right and bottom edges (those pixels get the rays the image's formula gives
    /// them). `(x, y)` count from the whole image's corner also for a sub-window's window.
    pub fn sub_window(
        &self,
        x: u32,
        y: u32,
        width: u32,
        height: u32,
    ) -> Result<Self, ProjectionError> {
        check_image(width, height, self.eye)?;
        let (image_width, image_height) = self.image_size();
        let too_far = u64::from(x) + u64::from(width) > EXACT_PIXEL_LIMIT
            || u64::from(y) + u64::from(height) > EXACT_PIXEL_LIMIT;
        if too_far {
            return Err(ProjectionError::SubWindowTooFar {
                x,
                y,
                width,
                height,
            });
        }
        Ok(PinholeProjection {
            width,
            height,
            window: [x, y, image_width, image_height],
            ..*self
        })
    }

    /// `(x0, y0)`: the whole image's pixel that is this image's pixel `(0, 0)`.
    pub fn window_offset(&self) -> (u32, u32) {
        (self.window[0], self.window[1])
    }

    /// `(W, H)`: the size of the whole image this one is a window of (its own size when
    /// it is whole).
    pub fn image_size(&self) -> (u32, u32) {
        (self.window[2], self.window[3])
    }

    /// A camera at `eye` looking at `target`, `up_hint` roughly up, vertical
    /// field of view `fov_y` radians.
    pub fn look_at(
        eye: Vec3,
        target: Vec3,
        up_hint: Vec3,
        fov_y: f32,
        width: u32,
        height: u32,
    ) -> Result<Self, ProjectionError> {
        let forward = (target - eye).normalize_or_zero();
        let right = forward.cross(up_hint).normalize_or_zero();
        if forward == Vec3::ZERO || right == Vec3::ZERO {
            return Err(ProjectionError::DegenerateLookAt);
        }
        let up = right.cross(forward);
        Self::new(eye, forward, right, up, (fov_y * 0.5).tan(), width, height)
    }

    /// The view axis (what a GPU camera uniform must carry, with the rest).
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// The screen's rightward axis.
    pub fn right(&self) -> Vec3 {
        self.right
    }

    /// The screen's upward axis (`up'`).
    pub fn up(&self) -> Vec3 {
        self.up
    }

    /// `tan(fov_y / 2)`.
    pub fn tan_half_fov_y(&self) -> f32 {
        self.tan_half_fov_y
    }

    /// `(dot(q, right), dot(q, up), dot(q, forward))` for `q = p - eye`.
    fn camera_space(&self, p: Vec3) -> Vec3 {
        let q = p - self.eye;
        Vec3::new(dot3(q, self.right), dot3(q, self.up), dot3(q, self.forward))
    }

    /// Screen position of camera-space `c` with `c.z > 0`: inverse of `pixel_ray`.
    fn screen_of_camera_point(&self, c: Vec3) -> (f32, f32) {
        let [x0, y0, w, h] = self.window.map(|v| v as f32);
        let half_width = self.tan_half_fov_y * w / h;
        let x = (c.x / c.z / half_width + 1.0) * 0.5 * w - x0;
        let y = (1.0 - c.y / c.z / self.tan_half_fov_y) * 0.5 * h - y0;
        (x, y)
    }
}

/// Sutherland–Hodgman clip of a camera-space triangle to `z >= near`.
///
/// Returns up to 4 vertices (a triangle clipped by one plane keeps at most
/// 4) and their count; 0 when the triangle lies entirely in front of `near`.
/// Intersection points get `z = near` exactly, so their depth is not rounded below it.
pub fn clip_to_near_plane(triangle: [Vec3; 3], near: f32) -> ([Vec3; 4], usize) {
    let mut out = [Vec3::ZERO; 4];
    let mut count = 0;
    for i in 0..3 {
        let a = triangle[i];
        let b = triangle[(i + 1) % 3];
        let (a_in, b_in) = (a.z >= near, b.z >= near);
        if a_in {
            out[count] = a;
            count += 1;
        }
        if a_in != b_in {
            let s = (near - a.z) / (b.z - a.z);
            let mut p = a + (b - a) * s;
            p.z = near;
            out[count] = p;
            count += 1;
        }
    }
    (out, count)
}

impl Projection for PinholeProjection {
    fn eye(&self) -> Vec3 {
        self.eye
    }

    fn width(&self) -> u32 {
        self.width
    }

    fn height(&self) -> u32 {
        self.height
    }

    fn project(&self, p: Vec3) -> Option<ScreenPoint> {
        let c = self.camera_space(p);
        (c.z > 0.0).then(|| {
            let (x, y) = self.screen_of_camera_point(c);
            ScreenPoint { x, y, depth: c.z }
        })
    }

    fn pixel_ray(&self, x: u32, y: u32) -> Vec3 {
        // x0 + x is below 2^24 (`sub_window`), so the sum is exact: the whole image's ray.
        let [x0, y0, w, h] = self.window.map(|v| v as f32);
        let sx = (2.0 * (x as f32 + x0 + 0.5) / w - 1.0) * self.tan_half_fov_y * w / h;
        let sy = (1.0 - 2.0 * (y as f32 + y0 + 0.5) / h) * self.tan_half_fov_y;
        unit(self.right * sx + self.up * sy + self.forward)
    }

    fn depth_per_unit_t(&self, dir: Vec3) -> f32 {
        dot3(dir, self.forward)
    }

    /// Clips the triangle to `depth >= near_clip` in camera space and bounds the
    /// projected vertices of the clipped polygon: a convex polygon in front of
    /// the eye projects to the convex hull of its projected vertices, so this is exact.
    fn footprint(&self, triangle: &[Vec3; 3], near_clip: f32) -> Option<Footprint> {
        let camera = triangle.map(|p| self.camera_space(p));
        let (polygon, count) = clip_to_near_plane(camera, near_clip);
        if count == 0 {
            return None;
        }
        let mut f = Footprint {
            x_min: f32::INFINITY,
            x_max: f32::NEG_INFINITY,
            y_min: f32::INFINITY,
            y_max: f32::NEG_INFINITY,
            depth_min: f32::INFINITY,
            depth_max: f32::NEG_INFINITY,
        };
        for c in &polygon[..count] {
            let (x, y) = self.screen_of_camera_point(*c);
            f.x_min = f.x_min.min(x);
            f.x_max = f.x_max.max(x);
            f.y_min = f.y_min.min(y);
            f.y_max = f.y_max.max(y);
            f.depth_min = f.depth_min.min(c.z);
            f.depth_max = f.depth_max.max(c.z);
        }
        Some(f)
    }
}

/// A point light seen as a camera: an equirectangular (azimuth × elevation) image of a
/// window `[φ0, φ1] × [θ0, θ1]` of the sphere (the whole sphere by default; light grids fit
/// it to the points their shadow rays start from).
///
/// Pixel `(x, y)` looks at azimuth `φ = φ0 + (φ1 - φ0)(x+0.5)/W` (0 = `forward`,
/// `+π/2` = `right`) and elevation `θ = θ1 - (θ1 - θ0)(y+0.5)/H` (`+π/2` = `up`,
/// row 0 at the top): `dir = cos θ (cos φ·forward + sin φ·right) + sin θ·up`.
/// Depth is the distance from the light; triangles wholly beyond the depth limit get no
/// footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphericalProjection {
    light: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    width: u32,
    height: u32,
    azimuth: (f32, f32),
    elevation: (f32, f32),
    depth_limit: f32,
}

/// Angular padding (radians) added to spherical footprints against rounding.
const SPHERICAL_ANGLE_PAD: f32 = 1e-4;

/// Rounding allowance of a triangle's nearest distance from the light, relative to its
/// farthest corner's.
const NEAREST_DISTANCE_PAD: f32 = 1e-6;

/// Distance from the origin to the segment `a..b`.
fn segment_distance(a: Vec3, b: Vec3) -> f32 {
    let e = b - a;
    let ee = dot3(e, e);
    let s = if ee > 0.0 {
        (-dot3(a, e) / ee).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let p = a + e * s;
    dot3(p, p).sqrt()
}

/// A lower bound of the distance from the light (the origin of the corners `q`, normal `n`)
/// to the triangle: the plane's distance where the light's foot on the plane lies inside the
/// triangle, else the nearest edge's, less an allowance for its rounding. A triangle seen
/// edge-on from afar has a plane distance far below its nearest point's, which listed it in
/// slices long before any ray could meet it. NaN falls back to 0.
fn nearest_distance(q: [Vec3; 3], n: Vec3, plane_distance: f32, depth_max: f32) -> f32 {
    let side = [0, 1, 2].map(|i| dot3(cross3(q[i], q[(i + 1) % 3]), n));
    let inside = side.iter().all(|&s| s >= 0.0) || side.iter().all(|&s| s <= 0.0);
    let nearest = if inside {
        plane_distance
    } else {
        let edge = segment_distance(q[0], q[1])
            .min(segment_distance(q[1], q[2]))
            .min(segment_distance(q[2], q[0]));
        edge - NEAREST_DISTANCE_PAD * depth_max
    };
    if nearest > 0.0 {
        nearest
    } else {
        0.0
    }
}

impl SphericalProjection {
    /// A spherical image around `light` with orthonormal `forward`, `right`, `up` axes.
    pub fn new(
        light: Vec3,
        forward: Vec3,
        right: Vec3,
        up: Vec3,
        width: u32,
        height: u32,
    ) -> Result<Self, ProjectionError> {
        check_image(width, height, light)?;
        if !is_orthonormal([forward, right, up]) {
            return Err(ProjectionError::NonOrthonormalBasis);
        }
        Ok(SphericalProjection {
            light,
            forward,
            right,
            up,
            width,
            height,
            azimuth: (-PI, PI),
            elevation: (-FRAC_PI_2, FRAC_PI_2),
            depth_limit: f32::INFINITY,
        })
    }

    /// The same light and axes imaging only `azimuth` x `elevation` (radians, increasing,
    /// within the sphere's ranges), for triangles nearer than `depth_limit`.
    pub fn with_window(
        self,
        azimuth: (f32, f32),
        elevation: (f32, f32),
        depth_limit: f32,
    ) -> Result<Self, ProjectionError> {
        let inside = |(lo, hi): (f32, f32), limit: f32| lo >= -limit && lo < hi && hi <= limit;
        if !(inside(azimuth, PI) && inside(elevation, FRAC_PI_2)) {
            return Err(ProjectionError::InvalidWindow { azimuth, elevation });
        }
        Ok(SphericalProjection {
            azimuth,
            elevation,
            depth_limit,
            ..self
        })
    }

    /// `(min, max)` azimuth of the window, radians.
    pub fn azimuth_range(&self) -> (f32, f32) {
        self.azimuth
    }

    /// `(min, max)` elevation of the window, radians.
    pub fn elevation_range(&self) -> (f32, f32) {
        self.elevation
    }

    /// Triangles whose nearest point is farther from the light get no footprint.
    pub fn depth_limit(&self) -> f32 {
        self.depth_limit
    }

    /// Direction of azimuth 0, elevation 0.
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// Direction of azimuth +π/2.
    pub fn right(&self) -> Vec3 {
        self.right
    }

    /// Direction of elevation +π/2.
    pub fn up(&self) -> Vec3 {
        self.up
    }

    /// (azimuth, elevation) of a non-zero offset `q` from the light.
    fn angles(&self, q: Vec3) -> (f32, f32) {
        let (lx, ly, lz) = (dot3(q, self.right), dot3(q, self.up), dot3(q, self.forward));
        let r = dot3(q, q).sqrt();
        (lx.atan2(lz), (ly / r).clamp(-1.0, 1.0).asin())
    }

    /// The lowest and highest elevation inside the great arc from unit direction `a` to
    /// `b`, where the arc's circle has its lowest or highest point there (`+inf`, `-inf`
    /// where it has none).
    fn arc_elevation_extremes(&self, a: Vec3, b: Vec3) -> (f32, f32) {
        let mut extremes = (f32::INFINITY, f32::NEG_INFINITY);
        let n = cross3(a, b);
        // The circle's highest point, times |n|^2; its lowest is the opposite point.
        let top = self.up * dot3(n, n) - n * dot3(self.up, n);
        // Also NaN: no extreme (the corners bound the arc).
        if dot3(top, top).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return extremes;
        }
        let after_a = dot3(cross3(a, top), n);
        let before_b = dot3(cross3(top, b), n);
        let elevation = self.angles(top).1;
        if after_a >= 0.0 && before_b >= 0.0 {
            extremes.1 = elevation;
        }
        if after_a <= 0.0 && before_b <= 0.0 {
            extremes.0 = -elevation;
        }
        extremes
    }

    /// Within a cap that holds no pole and does not cross the seam, the directions to a
    /// triangle (a spherical triangle bounded by three great arcs) reach their azimuth
    /// extremes at corners (azimuth is monotone along such an arc) and their elevation
    /// extremes at corners or at an arc's highest or lowest point: the padded box of those
    /// narrows the cap's footprint `cap` (much, for long thin triangles). NaN keeps the cap's.
    fn tightened(&self, cap: Footprint, directions: [Vec3; 3]) -> Footprint {
        let mut azimuth = (f32::INFINITY, f32::NEG_INFINITY);
        let mut elevation = (f32::INFINITY, f32::NEG_INFINITY);
        for i in 0..3 {
            let (a, e) = self.angles(directions[i]);
            azimuth = (azimuth.0.min(a), azimuth.1.max(a));
            let arc = self.arc_elevation_extremes(directions[i], directions[(i + 1) % 3]);
            elevation = (elevation.0.min(e).min(arc.0), elevation.1.max(e).max(arc.1));
        }
        let mut f = cap;
        let x_min = self.x_of_azimuth(azimuth.0 - SPHERICAL_ANGLE_PAD);
        let x_max = self.x_of_azimuth(azimuth.1 + SPHERICAL_ANGLE_PAD);
        let y_min = self.y_of_elevation(elevation.1 + SPHERICAL_ANGLE_PAD);
        let y_max = self.y_of_elevation(elevation.0 - SPHERICAL_ANGLE_PAD);
        if x_min > f.x_min {
            f.x_min = x_min;
        }
        if x_max < f.x_max {
            f.x_max = x_max;
        }
        if y_min > f.y_min {
            f.y_min = y_min;
        }
        if y_max < f.y_max {
            f.y_max = y_max;
        }
        f
    }

    fn x_of_azimuth(&self, azimuth: f32) -> f32 {
        let (lo, hi) = self.azimuth;
        (azimuth - lo) / (hi - lo) * self.width as f32
    }

    fn y_of_elevation(&self, elevation: f32) -> f32 {
        let (lo, hi) = self.elevation;
        (hi - elevation) / (hi - lo) * self.height as f32
    }
}

impl Projection for SphericalProjection {
    fn eye(&self) -> Vec3 {
        self.light
    }

    fn width(&self) -> u32 {
        self.width
    }

    fn height(&self) -> u32 {
        self.height
    }

    fn project(&self, p: Vec3) -> Option<ScreenPoint> {
        let q = p - self.light;
        let depth = dot3(q, q).sqrt();
        (depth > 0.0).then(|| {
            let (azimuth, elevation) = self.angles(q);
            ScreenPoint {
                x: self.x_of_azimuth(azimuth),
                y: self.y_of_elevation(elevation),
                depth,
            }
        })
    }

    fn pixel_ray(&self, x: u32, y: u32) -> Vec3 {
        let (a0, a1) = self.azimuth;
        let (e0, e1) = self.elevation;
        let azimuth = a0 + (a1 - a0) * (x as f32 + 0.5) / self.width as f32;
        let elevation = e1 - (e1 - e0) * (y as f32 + 0.5) / self.height as f32;
        let horizontal = self.forward * azimuth.cos() + self.right * azimuth.sin();
        unit(horizontal * elevation.cos() + self.up * elevation.sin())
    }

    fn depth_per_unit_t(&self, _dir: Vec3) -> f32 {
        // Pixel rays are unit length, so t is the distance from the light.
        1.0
    }

    /// Conservative bound: the directions to the triangle lie in the
    /// cone (spherical cap) around the mean vertex direction that holds the
    /// three vertex directions (a cone narrower than a half space is convex).
    /// The cap's elevation range is `θc ± α`; its azimuth range is
    /// `φc ± asin(sin α / cos θc)`. The whole width is used when the cap holds
    /// a pole or crosses the ±π seam, and the whole image when the cap is a
    /// half space or wider (light close to the triangle or in its plane).
    /// Otherwise the box of the corners' angles and the edges' elevation
    /// extremes narrows the cap's (`tightened`).
    /// Depth lies between the triangle's nearest distance (`nearest_distance`)
    /// and its farthest vertex.
    fn footprint(&self, triangle: &[Vec3; 3], near_clip: f32) -> Option<Footprint> {
        let q = triangle.map(|p| p - self.light);
        let distance = q.map(|v| dot3(v, v).sqrt());
        let depth_max = distance[0].max(distance[1]).max(distance[2]);
        if depth_max < near_clip {
            return None;
        }
        let n = cross3(q[1] - q[0], q[2] - q[0]);
        // The plane distance can round an ulp above the nearest vertex distance for a small
        // triangle facing the light: never let it exceed depth_max.
        let plane_distance = dot3(n, q[0]).abs() / dot3(n, n).sqrt();
        let nearest_vertex = distance[0].min(distance[1]).min(distance[2]);
        let depth_min = nearest_distance(q, n, plane_distance, depth_max).min(nearest_vertex);
        if depth_min > self.depth_limit {
            return None;
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let whole_image = Footprint {
            x_min: 0.0,
            x_max: w,
            y_min: 0.0,
            y_max: h,
            depth_min,
            depth_max,
        };
        // Also catches NaN vertices.
        if !distance.iter().all(|&r| r > 0.0) {
            return Some(whole_image);
        }
        let directions = [0, 1, 2].map(|i| q[i] / distance[i]);
        let sum = directions[0] + directions[1] + directions[2];
        if dot3(sum, sum) <= 1e-6 {
            return Some(whole_image);
        }
        let centre = unit(sum);
        let cos_alpha = directions
            .iter()
            .map(|d| dot3(*d, centre))
            .fold(1.0f32, f32::min);
        let alpha = cos_alpha.clamp(-1.0, 1.0).acos() + SPHERICAL_ANGLE_PAD;
        if alpha >= FRAC_PI_2 {
            return Some(whole_image);
        }
        let (azimuth, elevation) = self.angles(centre);
        let mut f = Footprint {
            y_min: self.y_of_elevation(elevation + alpha),
            y_max: self.y_of_elevation(elevation - alpha),
            ..whole_image
        };
        if elevation.abs() + alpha < FRAC_PI_2 {
            let sin_half_width = alpha.sin() / elevation.cos();
            if sin_half_width < 1.0 {
                let half_width = sin_half_width.asin() + SPHERICAL_ANGLE_PAD;
                let (lo, hi) = (azimuth - half_width, azimuth + half_width);
                if lo >= -PI && hi <= PI {
                    f.x_min = self.x_of_azimuth(lo);
                    f.x_max = self.x_of_azimuth(hi);
                    f = self.tightened(f, directions);
                }
            }
        }
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn camera() -> PinholeProjection {
        PinholeProjection::look_at(
            Vec3::new(0.5, 1.0, 4.0),
            Vec3::ZERO,
            Vec3::Y,
            60f32.to_radians(),
            48,
            32,
        )
        .unwrap()
    }

    fn light() -> SphericalProjection {
        SphericalProjection::new(Vec3::new(0.1, 0.2, 0.3), Vec3::Z, Vec3::X, -Vec3::Y, 64, 32)
            .unwrap()
    }

    fn assert_round_trip(p: &impl Projection) {
        for y in 0..p.height() {
            for x in 0..p.width() {
                let dir = p.pixel_ray(x, y);
                assert!((dir.length() - 1.0).abs() < 1e-6);
                let s = p
                    .project(p.eye() + dir * 3.0)
                    .expect("pixel ray points are visible");
                assert!((s.x - (x as f32 + 0.5)).abs() < 1e-3, "x {x} -> {}", s.x);
                assert!((s.y - (y as f32 + 0.5)).abs() < 1e-3, "y {y} -> {}", s.y);
                assert!((s.depth - 3.0 * p.depth_per_unit_t(dir)).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn pinhole_pixel_rays_project_to_pixel_centres() {
        assert_round_trip(&camera());
    }

    #[test]
    fn spherical_pixel_rays_project_to_pixel_centres() {
        assert_round_trip(&light());
    }

    #[test]
    fn pinhole_convention_row_zero_is_up_and_centre_is_forward() {
        let cam =
            PinholeProjection::new(Vec3::ZERO, -Vec3::Z, Vec3::X, Vec3::Y, 1.0, 2, 2).unwrap();
        let top_left = cam.pixel_ray(0, 0);
        assert!(top_left.x < 0.0 && top_left.y > 0.0 && top_left.z < 0.0);
        let p = cam.project(Vec3::new(0.0, 0.0, -5.0)).unwrap();
        assert_eq!((p.x, p.y, p.depth), (1.0, 1.0, 5.0));
        // tan(fov/2) = 1: the top edge of the image is at 45 degrees.
        assert_eq!(cam.project(Vec3::new(0.0, 5.0, -5.0)).unwrap().y, 0.0);
        assert!(
            cam.project(Vec3::new(0.0, 0.0, 1.0)).is_none(),
            "behind the eye"
        );
    }

    #[test]
    fn spherical_convention_forward_right_up() {
        let l = SphericalProjection::new(Vec3::ZERO, Vec3::Z, Vec3::X, Vec3::Y, 360, 180).unwrap();
        let p = l.project(Vec3::new(0.0, 0.0, 2.0)).unwrap();
        assert!((p.x - 180.0).abs() < 1e-3 && (p.y - 90.0).abs() < 1e-3 && p.depth == 2.0);
        assert!(
            (l.project(Vec3::X).unwrap().x - 270.0).abs() < 1e-3,
            "right is +90 degrees"
        );
        assert!(l.project(Vec3::Y).unwrap().y.abs() < 1e-3, "up is row 0");
        assert!(l.project(Vec3::ZERO).is_none());
    }

    #[test]
    fn invalid_projections_are_errors() {
        let e = Vec3::ZERO;
        assert_eq!(
            PinholeProjection::new(e, Vec3::Z, Vec3::X, Vec3::Y, 1.0, 0, 4),
            Err(ProjectionError::EmptyImage {
                width: 0,
                height: 4
            })
        );
        assert_eq!(
            PinholeProjection::new(e, Vec3::Z, Vec3::X, Vec3::X, 1.0, 4, 4),
            Err(ProjectionError::NonOrthonormalBasis)
        );
        assert_eq!(
            PinholeProjection::new(e, Vec3::Z * 2.0, Vec3::X, Vec3::Y, 1.0, 4, 4),
            Err(ProjectionError::NonOrthonormalBasis)
        );
        assert!(matches!(
            PinholeProjection::new(e, Vec3::Z, Vec3::X, Vec3::Y, f32::NAN, 4, 4),
            Err(ProjectionError::InvalidFieldOfView(_))
        ));
        assert_eq!(
            PinholeProjection::new(
                Vec3::splat(f32::INFINITY),
                Vec3::Z,
                Vec3::X,
                Vec3::Y,
                1.0,
                4,
                4
            ),
            Err(ProjectionError::NonFiniteEye)
        );
        assert_eq!(
            PinholeProjection::look_at(e, e, Vec3::Y, 1.0, 4, 4),
            Err(ProjectionError::DegenerateLookAt)
        );
        assert_eq!(
            PinholeProjection::look_at(e, Vec3::Y, Vec3::Y, 1.0, 4, 4),
            Err(ProjectionError::DegenerateLookAt)
        );
        assert_eq!(
            SphericalProjection::new(e, Vec3::Z, Vec3::Z, Vec3::Y, 4, 4),
            Err(ProjectionError::NonOrthonormalBasis)
        );
    }

    #[test]
    fn clipping_keeps_the_part_beyond_the_near_plane() {
        let near = 1.0;
        let all_in = [
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(1.0, 0.0, 2.0),
            Vec3::new(0.0, 1.0, 3.0),
        ];
        let (p, n) = clip_to_near_plane(all_in, near);
        assert_eq!(&p[..n], &all_in);
        // One vertex behind: a quad, with the two new points on z = near.
        let one_out = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 2.0),
            Vec3::new(0.0, 2.0, 2.0),
        ];
        let (p, n) = clip_to_near_plane(one_out, near);
        assert_eq!(n, 4);
        assert_eq!(
            &p[..n],
            &[
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(2.0, 0.0, 2.0),
                Vec3::new(0.0, 2.0, 2.0),
                Vec3::new(0.0, 1.0, 1.0)
            ]
        );
        // Two vertices behind: a smaller triangle.
        let two_out = [
            Vec3::new(0.0, 0.0, 3.0),
            Vec3::new(2.0, 0.0, -1.0),
            Vec3::new(0.0, 2.0, -1.0),
        ];
        let (p, n) = clip_to_near_plane(two_out, near);
        assert_eq!(
            &p[..n],
            &[
                Vec3::new(0.0, 0.0, 3.0),
                Vec3::new(1.0, 0.0, 1.0),
                Vec3::new(0.0, 1.0, 1.0)
            ]
        );
        let (_, n) = clip_to_near_plane(two_out.map(|v| v - Vec3::Z * 5.0), near);
        assert_eq!(n, 0);
    }

    /// Every visible point of random triangles must project inside their footprint.
    fn assert_footprints_contain_points(p: &impl Projection, near_clip: f32, seed: u64) {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut checked = 0;
        for _ in 0..300 {
            let c = p.eye()
                + Vec3::new(
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                );
            let mut corner = || {
                c + Vec3::new(
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-2.0..2.0),
                )
            };
            let tri = [corner(), corner(), corner()];
            let footprint = p.footprint(&tri, near_clip);
            for _ in 0..50 {
                let (a, b) = (rng.random_range(0.0f32..1.0), rng.random_range(0.0f32..1.0));
                let (a, b) = if a + b > 1.0 {
                    (1.0 - a, 1.0 - b)
                } else {
                    (a, b)
                };
                let point = tri[0] + (tri[1] - tri[0]) * a + (tri[2] - tri[0]) * b;
                let Some(s) = p.project(point) else { continue };
                let in_image = (0.0..=p.width() as f32).contains(&s.x)
                    && (0.0..=p.height() as f32).contains(&s.y);
                if s.depth < near_clip || !in_image {
                    continue;
                }
                let f = footprint.expect("a visible point implies a footprint");
                let pad = 1e-3 * (1.0 + s.x.abs().max(s.y.abs()));
                assert!(
                    s.x >= f.x_min - pad && s.x <= f.x_max + pad,
                    "{s:?} outside {f:?}"
                );
                assert!(
                    s.y >= f.y_min - pad && s.y <= f.y_max + pad,
                    "{s:?} outside {f:?}"
                );
                assert!(
                    s.depth >= f.depth_min * (1.0 - 1e-5) && s.depth <= f.depth_max * (1.0 + 1e-5),
                    "{s:?} outside {f:?}"
                );
                checked += 1;
            }
        }
        assert!(checked > 1000, "enough visible sample points ({checked})");
    }

    #[test]
    fn pinhole_footprints_are_conservative() {
        assert_footprints_contain_points(&camera(), 0.05, 1);
    }

    #[test]
    fn spherical_footprints_are_conservative() {
        assert_footprints_contain_points(&light(), 0.05, 2);
    }

    /// Long thin triangles around the light: every point of their edges (where the
    /// directions' angular extremes lie, an edge's highest point included) projects inside
    /// the footprint, and the footprint is no more than a pixel wider or taller than the
    /// edges' projected points span (the bounding cap alone spans several times that).
    #[test]
    fn spherical_footprints_of_long_thin_triangles_are_tight_and_conservative() {
        let p = light().with_window((-1.2, 1.4), (-1.0, 0.9), 50.0).unwrap();
        let mut rng = StdRng::seed_from_u64(5);
        let mut tight = 0;
        for _ in 0..200 {
            let random = |rng: &mut StdRng| {
                Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
            };
            let centre = p.eye() + p.forward() * rng.random_range(1.0..3.0) + random(&mut rng);
            let along = random(&mut rng).normalize_or(Vec3::X) * rng.random_range(0.5..3.0);
            let across = random(&mut rng).normalize_or(Vec3::Y) * 0.01;
            let tri = [centre - along, centre + along, centre + across];
            let Some(f) = p.footprint(&tri, 0.05) else {
                continue;
            };
            // Caps that hold a pole or cross the seam keep the whole width, untightened.
            if f.x_min <= 0.0 && f.x_max >= p.width() as f32 {
                continue;
            }
            let mut x = (f32::INFINITY, f32::NEG_INFINITY);
            let mut y = x;
            for i in 0..3 {
                for k in 0..=400 {
                    let point = tri[i].lerp(tri[(i + 1) % 3], k as f32 / 400.0);
                    let s = p.project(point).unwrap();
                    assert!(
                        (f.x_min..=f.x_max).contains(&s.x) && (f.y_min..=f.y_max).contains(&s.y),
                        "{s:?} outside {f:?} of {tri:?}"
                    );
                    x = (x.0.min(s.x), x.1.max(s.x));
                    y = (y.0.min(s.y), y.1.max(s.y));
                }
            }
            assert!(f.x_max - f.x_min <= x.1 - x.0 + 1.0, "{f:?} against {x:?}");
            assert!(f.y_max - f.y_min <= y.1 - y.0 + 1.0, "{f:?} against {y:?}");
            tight += 1;
        }
        assert!(tight > 100, "{tight} triangles got a tightened footprint");
    }

    /// Triangles seen edge-on from afar (their plane passes 0.01 from the light, their
    /// points 1-5 away): the footprint's nearest depth is the triangle's nearest point's,
    /// not the plane's distance, and still below every point's.
    #[test]
    fn spherical_nearest_depth_of_edge_on_triangles_is_their_nearest_point() {
        let p = light();
        let mut rng = StdRng::seed_from_u64(6);
        for _ in 0..100 {
            let axis = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize_or(Vec3::Z);
            let (u, v) = axis.any_orthonormal_pair();
            let start = rng.random_range(-3.0..3.0f32);
            let tri = [0.0f32, 0.4, 0.9].map(|step| {
                let angle = start + step;
                p.eye()
                    + (u * angle.cos() + v * angle.sin()) * rng.random_range(1.0..5.0)
                    + axis * 0.01
            });
            let f = p.footprint(&tri, 0.05).unwrap();
            let mut nearest = f32::INFINITY;
            for i in 0..3 {
                for k in 0..=2000 {
                    let point = tri[i].lerp(tri[(i + 1) % 3], k as f32 / 2000.0);
                    nearest = nearest.min((point - p.eye()).length());
                }
            }
            assert!(f.depth_min <= nearest, "{f:?} above {nearest}");
            assert!(f.depth_min >= 0.99 * nearest, "{f:?} far below {nearest}");
        }
    }

    #[test]
    fn windowed_spherical_footprints_are_conservative_and_the_depth_limit_culls() {
        let window = ((-0.9, 1.3), (-0.4, 0.7));
        let unlimited = light()
            .with_window(window.0, window.1, f32::INFINITY)
            .unwrap();
        assert_footprints_contain_points(&unlimited, 0.05, 3);
        let windowed = light().with_window(window.0, window.1, 4.0).unwrap();
        let (x, y) = (17, 9);
        let d = windowed.pixel_ray(x, y);
        let s = windowed.project(windowed.eye() + d * 2.0).unwrap();
        assert!(
            (s.x - 17.5).abs() < 1e-3 && (s.y - 9.5).abs() < 1e-3,
            "{s:?}"
        );
        let (a, centre) = (d.any_orthonormal_vector(), windowed.eye() + d * 5.0);
        let far = [
            centre + a * 0.1,
            centre + d.cross(a) * 0.1,
            centre - a * 0.1,
        ];
        assert!(windowed.footprint(&far, 0.05).is_none());
        assert!(light().with_window((0.5, 0.5), (-0.1, 0.1), 1.0).is_err());
        assert!(light().with_window((-4.0, 0.5), (-0.1, 0.1), 1.0).is_err());
    }
}
