//! Shadow rays on the CPU: the oracle of the light grids and the shadow trace, operation for
//! operation as `shaders/shared/shadow_ray.wgsl` (products rounded on their own, sums left
//! to right), so on lavapipe the GPU starts its rays from the same bits.
//!
//! A primary hit's point is interpolated from its triangle's corners (`v0 + u·e1 + v·e2`),
//! whose rounding error scales with the corners' magnitude, and its shadow ray starts at
//! that point pushed off the surface by Wächter & Binder's scheme (*A Fast and Robust
//! Method for Avoiding Self-Intersection*, Ray Tracing Gems ch. 6): each coordinate moves
//! along the unit geometric normal by up to 256 ulps of itself (integer steps on its bit
//! pattern), so the offset follows the point's magnitude and no scene-scale epsilon is
//! needed; coordinates within 1/32 of zero, where ulps vanish, move by `n / 65536` instead.
//! The ray runs from that origin towards the light, `origin + t·(light - origin)` for
//! `0 < t < SHADOW_T_MAX` (just short of the light, so the light's own geometry, if any,
//! does not shadow it).

use glam::Vec3;

use super::intersect::{cross3, dot3};
use super::{Bvh, CullMode};
use crate::scene::GpuLight;

/// The shadow ray's `t_max`: `1 - 2^-16` of the way to the light.
pub const SHADOW_T_MAX: f32 = 1.0 - 1.0 / 65536.0;

/// A shadow ray: `origin + t·to_light` for `0 < t < SHADOW_T_MAX`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowRay {
    /// The offset origin.
    pub origin: Vec3,
    /// `light - origin` (not normalized).
    pub to_light: Vec3,
}

/// `v0 + u·(v1 - v0) + v·(v2 - v0)`, summed left to right.
pub fn surface_point(corners: [Vec3; 3], u: f32, v: f32) -> Vec3 {
    let [v0, v1, v2] = corners;
    v0 + (v1 - v0) * u + (v2 - v0) * v
}

/// The unit normal `e1 × e2 / |e1 × e2|` (NaN for a zero-area triangle).
pub fn unit_normal(corners: [Vec3; 3]) -> Vec3 {
    let [v0, v1, v2] = corners;
    let n = cross3(v1 - v0, v2 - v0);
    n / dot3(n, n).sqrt()
}

/// Wächter & Binder's offset of `p` along the unit normal `n` (see the module docs).
pub fn offset_ray_origin(p: Vec3, n: Vec3) -> Vec3 {
    const ORIGIN: f32 = 1.0 / 32.0;
    const FLOAT_SCALE: f32 = 1.0 / 65536.0;
    const INT_SCALE: f32 = 256.0;
    let axis = |p: f32, n: f32| {
        if p.abs() < ORIGIN {
            return p + FLOAT_SCALE * n;
        }
        // Truncation toward zero, as WGSL's i32(f32).
        let steps = (INT_SCALE * n) as i32;
        let steps = if p < 0.0 { -steps } else { steps };
        f32::from_bits((p.to_bits() as i32).wrapping_add(steps) as u32)
    };
    Vec3::new(axis(p.x, n.x), axis(p.y, n.y), axis(p.z, n.z))
}

/// Whether `light` can light `point`, whose unit geometric normal facing the viewer is
/// `facing`: the light is on that side, within its range and inside a spot's outer cone.
/// Only such points cast a shadow ray (and only they can receive the light).
// Negated comparisons, as in the WGSL: a NaN fails every test.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn light_reaches(light: &GpuLight, point: Vec3, facing: Vec3) -> bool {
    let offset = Vec3::from(light.position) - point;
    let distance = dot3(offset, offset).sqrt();
    if !(distance > 0.0) {
        return false;
    }
    let to_light = offset / distance;
    if !(dot3(facing, to_light) > 0.0) {
        return false;
    }
    if light.range > 0.0 && !(distance < light.range) {
        return false;
    }
    if light.kind == GpuLight::SPOT
        && !(-dot3(Vec3::from(light.direction), to_light) > light.cos_outer)
    {
        return false;
    }
    true
}

/// The shadow ray of a primary hit at barycentrics `(u, v)` of the triangle `corners`, seen
/// along `view` (the pixel ray's direction), towards `light`; `None` when the light cannot
/// light the point.
pub fn shadow_ray(
    corners: [Vec3; 3],
    u: f32,
    v: f32,
    view: Vec3,
    light: &GpuLight,
) -> Option<ShadowRay> {
    let point = surface_point(corners, u, v);
    let mut facing = unit_normal(corners);
    if dot3(facing, view) > 0.0 {
        facing = -facing;
    }
    if !light_reaches(light, point, facing) {
        return None;
    }
    let origin = offset_ray_origin(point, facing);
    Some(ShadowRay {
        origin,
        to_light: Vec3::from(light.position) - origin,
    })
}

/// Whether the light is unoccluded along `ray`: nothing in `bvh` hit for
/// `0 < t < SHADOW_T_MAX`, single-sided triangles only on their side facing the light.
pub fn light_visible(bvh: &Bvh<'_>, ray: &ShadowRay) -> bool {
    !bvh.any_hit_culled(
        ray.origin,
        ray.to_light,
        0.0,
        SHADOW_T_MAX,
        CullMode::SingleSidedFrontFaces,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::TriangleSet;

    fn point_light(position: Vec3) -> GpuLight {
        GpuLight {
            position: position.to_array(),
            kind: GpuLight::POINT,
            intensity: 1.0,
            cos_inner: -1.0,
            cos_outer: -1.0,
            ..Default::default()
        }
    }

    #[test]
    fn offset_leaves_the_plane_at_every_scale_and_stays_close() {
        let n = Vec3::Y;
        for scale in [1e-3f32, 1.0, 1e3, 1e6] {
            let p = Vec3::new(0.3, 0.7, -0.2) * scale;
            let o = offset_ray_origin(p, n);
            assert!(o.y > p.y, "scale {scale}: moved up");
            assert!(
                o.y - p.y < 1e-4 * scale.max(1.0),
                "scale {scale}: small step"
            );
            // A ray from the offset origin along the surface does not hit the plane.
            let floor = [
                Vec3::new(-2.0, 0.7, -2.0) * scale,
                Vec3::new(-2.0, 0.7, 2.0) * scale,
                Vec3::new(2.0, 0.7, 0.0) * scale,
            ];
            let set = TriangleSet::new(&[floor], &[false]).unwrap();
            let bvh = Bvh::build(&set);
            let light = point_light(Vec3::new(1.5, 0.71, 0.0) * scale);
            let ray = shadow_ray(floor, 0.25, 0.25, -Vec3::Y, &light).unwrap();
            assert!(
                light_visible(&bvh, &ray),
                "scale {scale}: no self-shadowing"
            );
        }
    }

    #[test]
    fn occluders_between_the_point_and_the_light_shadow_it_from_their_lit_side_only() {
        let floor = [
            Vec3::new(-1.0, 0.0, -1.0),
            Vec3::new(-1.0, 0.0, 1.0),
            Vec3::new(1.0, 0.0, 0.0),
        ];
        // Faces up, towards the light, when wound this way; `flipped` faces the floor.
        let roof = [
            Vec3::new(-1.0, 1.0, -1.0),
            Vec3::new(-1.0, 1.0, 1.0),
            Vec3::new(1.0, 1.0, 0.0),
        ];
        let flipped = [roof[0], roof[2], roof[1]];
        let light = point_light(Vec3::new(0.0, 2.0, 0.0));
        let ray = shadow_ray(floor, 0.3, 0.3, -Vec3::Y, &light).unwrap();
        for (occluder, double_sided, visible) in [
            (roof, false, false),
            (flipped, false, true),
            (roof, true, false),
            (flipped, true, false),
        ] {
            let set = TriangleSet::new(&[floor, occluder], &[false, double_sided]).unwrap();
            assert_eq!(light_visible(&Bvh::build(&set), &ray), visible);
        }
        // Below the floor the light does not reach the point at all.
        assert!(shadow_ray(floor, 0.3, 0.3, -Vec3::Y, &point_light(-Vec3::Y)).is_none());
    }

    #[test]
    fn spot_cone_and_range_bound_the_lit_points() {
        let mut spot = point_light(Vec3::new(0.0, 1.0, 0.0));
        spot.kind = GpuLight::SPOT;
        spot.direction = [0.0, -1.0, 0.0];
        spot.cos_outer = 0.9;
        assert!(light_reaches(&spot, Vec3::ZERO, Vec3::Y));
        assert!(!light_reaches(&spot, Vec3::new(1.0, 0.0, 0.0), Vec3::Y));
        let mut ranged = point_light(Vec3::new(0.0, 1.0, 0.0));
        ranged.range = 0.5;
        assert!(!light_reaches(&ranged, Vec3::ZERO, Vec3::Y));
    }
}
