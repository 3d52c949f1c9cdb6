//! The spawning of secondary rays on the CPU, operation for operation as `children_of` in
//! `shaders/shared/bounce.wgsl` (products rounded on their own, sums left to right), for tests
//! that rebuild a frame's secondary rays from its primary hits.

use glam::Vec3;

use crate::reference::intersect::dot3;
use crate::reference::shadow::offset_ray_origin;
use crate::uniform_grid::Ray;

/// What the spawning of a hit's children needs of its surface (`Surface` in
/// `shaders/shared/surface.wgsl`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceSample {
    /// The hit point, interpolated from the triangle's corners.
    pub point: Vec3,
    /// Unit shading normal on the side the ray comes from.
    pub normal: Vec3,
    /// Unit geometric normal on the side the ray comes from.
    pub facing: Vec3,
    /// Whether the ray meets the side the triangle's winding faces.
    pub front: bool,
    /// Mirror reflectance, clamped to 0..1.
    pub mirror: [f32; 3],
    /// Transmission, clamped to 0..1.
    pub transmission: f32,
    /// Index of refraction.
    pub ior: f32,
}

/// One secondary ray and the weight its radiance carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Child {
    /// The ray (unit direction, `0 < t < inf`).
    pub ray: Ray,
    /// Its weight relative to the pixel.
    pub weight: [f32; 3],
}

fn unit3(v: Vec3) -> Vec3 {
    v / dot3(v, v).sqrt()
}

fn reflect_about(d: Vec3, n: Vec3) -> Vec3 {
    d - n * (2.0 * dot3(d, n))
}

/// The Fresnel reflectance of unpolarized light at a dielectric boundary, for the cosine of
/// the incident angle `cos_i` and relative index `eta` (from the ray's side to the other):
/// `None` under total internal reflection.
pub fn fresnel(cos_i: f32, eta: f32) -> Option<(f32, f32)> {
    let sin2_t = (eta * eta) * (1.0 - cos_i * cos_i);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let eta_cos_i = eta * cos_i;
    let eta_cos_t = eta * cos_t;
    let rs = (eta_cos_i - cos_t) / (eta_cos_i + cos_t);
    let rp = (cos_i - eta_cos_t) / (cos_i + eta_cos_t);
    Some((0.5 * (rs * rs + rp * rp), cos_t))
}

/// The children of a hit of a ray with unit direction `d` carrying `weight`: reflection
/// first, then refraction (see [`crate::secondary`] for the weights).
// A negated comparison, as in the WGSL: a NaN direction falls back to the geometric normal.
#[allow(clippy::neg_cmp_op_on_partial_ord)]
pub fn children_of(d: Vec3, weight: [f32; 3], s: &SurfaceSample) -> Vec<Child> {
    let n = s.normal;
    let cos_i = (-dot3(d, n)).clamp(0.0, 1.0);
    let mut reflected_weight = s.mirror;
    let mut refracted_weight = 0.0;
    let mut refracted = Vec3::ZERO;
    if s.transmission > 0.0 {
        let eta = if s.front { 1.0 / s.ior } else { s.ior };
        match fresnel(cos_i, eta) {
            None => reflected_weight = reflected_weight.map(|m| m + s.transmission),
            Some((f, cos_t)) => {
                reflected_weight = reflected_weight.map(|m| m + s.transmission * f);
                refracted_weight = s.transmission * (1.0 - f);
                refracted = unit3(d * eta + n * (eta * cos_i - cos_t));
            }
        }
    }
    let times = |w: [f32; 3], k: [f32; 3]| [w[0] * k[0], w[1] * k[1], w[2] * k[2]];
    let positive = |w: [f32; 3]| w[0].max(w[1]).max(w[2]) > 0.0;
    let ray = |origin: Vec3, direction: Vec3| Ray {
        origin: origin.into(),
        t_min: 0.0,
        direction: direction.into(),
        t_max: f32::INFINITY,
    };
    let mut children = Vec::new();
    let reflect_w = times(weight, reflected_weight);
    if positive(reflect_w) {
        let mut r = unit3(reflect_about(d, n));
        if !(dot3(r, s.facing) > 0.0) {
            r = unit3(reflect_about(d, s.facing));
        }
        children.push(Child {
            ray: ray(offset_ray_origin(s.point, s.facing), r),
            weight: reflect_w,
        });
    }
    let refract_w = weight.map(|w| w * refracted_weight);
    if positive(refract_w) {
        children.push(Child {
            ray: ray(offset_ray_origin(s.point, -s.facing), refracted),
            weight: refract_w,
        });
    }
    children
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glass(front: bool, ior: f32) -> SurfaceSample {
        SurfaceSample {
            point: Vec3::new(0.0, 0.0, 0.0),
            normal: Vec3::Z,
            facing: Vec3::Z,
            front,
            mirror: [0.0; 3],
            transmission: 1.0,
            ior,
        }
    }

    #[test]
    fn normal_incidence_on_glass_reflects_four_percent() {
        let children = children_of(-Vec3::Z, [1.0; 3], &glass(true, 1.5));
        assert_eq!(children.len(), 2);
        assert!((children[0].weight[0] - 0.04).abs() < 1e-6);
        assert!((children[1].weight[0] - 0.96).abs() < 1e-6);
        assert_eq!(Vec3::from(children[0].ray.direction), Vec3::Z);
        assert_eq!(Vec3::from(children[1].ray.direction), -Vec3::Z);
    }

    #[test]
    fn refraction_follows_snell_and_grazing_exit_is_totally_reflected() {
        let d = Vec3::new(0.6, 0.0, -0.8);
        let children = children_of(d, [1.0; 3], &glass(true, 1.5));
        let t = Vec3::from(children[1].ray.direction);
        // sin of the refracted angle = sin of the incident one / 1.5.
        assert!((t.x - 0.6 / 1.5).abs() < 1e-6, "{t}");
        // Leaving glass at 45 degrees (past the critical 41.8): all reflected.
        let d = Vec3::new(0.5f32.sqrt(), 0.0, -(0.5f32.sqrt()));
        let children = children_of(d, [0.5; 3], &glass(false, 1.5));
        assert_eq!(children.len(), 1);
        assert_eq!(children[0].weight, [0.5; 3]);
    }

    #[test]
    fn a_diffuse_surface_has_no_children() {
        let surface = SurfaceSample {
            transmission: 0.0,
            ..glass(true, 1.5)
        };
        assert!(children_of(-Vec3::Z, [1.0; 3], &surface).is_empty());
    }
}
