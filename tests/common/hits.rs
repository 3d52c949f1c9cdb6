//! Comparing GPU hits with CPU references on any conforming adapter.
//!
//! The rule: two results for one ray agree when they name the same triangle (or both miss)
//! with `t`, `u` and `v` within [`T_ULPS`] / [`BARYCENTRIC_ULPS`], or when they differ by a
//! tie verified in f64: each named triangle really is hit in f64 up to [`RELATIVE_TOLERANCE`]
//! of the scene's scale, and either their f64 distances are equal within that tolerance
//! (a shared edge, coplanar overlap) or the triangle only one side hit passes within that
//! tolerance of the ray (a graze that rounding decides). On adapters where the GPU is known to
//! be bit-identical with the CPU (lavapipe's Vulkan driver: correctly rounded division, and
//! the contraction guard of `shaders/shared/exact_math.wgsl`), bit equality is asserted too.
#![allow(dead_code)]

use glam::Vec3;
use gridrt::internals::camera_grid::Projection;
use gridrt::internals::reference::{CullMode, CulledFace, RayHit, ReferenceError, TriangleSet};
use gridrt::scene::Scene;

/// `t` of the same triangle may differ by this many ulps between adapters (division and
/// square root need not be correctly rounded on GPUs: 2.5 ulp each in WebGPU).
pub const T_ULPS: u32 = 64;
/// `u`, `v` of the same triangle may differ by this many ulps of 1.0.
pub const BARYCENTRIC_ULPS: u32 = 64;
/// A tie or graze is accepted within this fraction of the ray's scale (the largest
/// coordinate among its origin, the hit point and the triangle's corners): ~84 f32 ulps.
pub const RELATIVE_TOLERANCE: f64 = 1e-5;

/// Whether this adapter's hits are bit-identical with the CPU mirrors.
pub fn bit_exact_adapter() -> bool {
    let info = &super::gpu().adapter_info;
    info.backend == wgpu::Backend::Vulkan && info.driver == "llvmpipe"
}

/// One ray as the tracer saw it.
#[derive(Clone, Copy, Debug)]
pub struct TestRay {
    pub origin: Vec3,
    pub dir: Vec3,
    pub t_min: f32,
    pub t_max: f32,
    pub cull: CullMode,
}

/// The primary ray of pixel `i` (row-major) as the grid tracers shoot it: from the eye,
/// starting at `near_clip` depth, single-sided back faces culled.
pub fn pixel_test_ray(camera: &impl Projection, near_clip: f32, i: usize) -> TestRay {
    let (x, y) = (i as u32 % camera.width(), i as u32 / camera.width());
    let dir = camera.pixel_ray(x, y);
    TestRay {
        origin: camera.eye(),
        dir,
        t_min: near_clip / camera.depth_per_unit_t(dir),
        t_max: f32::INFINITY,
        cull: CullMode::SingleSidedBackFaces,
    }
}

/// Distance in ulps between two finite f32 of the same sign (u32::MAX across signs).
pub fn ulps(a: f32, b: f32) -> u32 {
    if a == b {
        return 0;
    }
    if a.is_sign_negative() != b.is_sign_negative() {
        return u32::MAX;
    }
    a.to_bits().abs_diff(b.to_bits())
}

/// The f64 intersection of `ray` with triangle `id`'s plane: (t, whether the point lies in
/// the triangle, its distance to the triangle's boundary, the configuration's scale), or
/// `None` when the ray is parallel to the plane.
pub fn exact_hit(set: &TriangleSet, id: u32, ray: &TestRay) -> Option<(f64, bool, f64, f64)> {
    let corners = set.vertices()[id as usize].map(|p| p.as_dvec3());
    let [p0, p1, p2] = corners;
    let o = ray.origin.as_dvec3();
    let d = ray.dir.as_dvec3();
    let n = (p1 - p0).cross(p2 - p0);
    let denom = n.dot(d);
    if denom == 0.0 || !denom.is_finite() {
        return None;
    }
    let t = n.dot(p0 - o) / denom;
    let p = o + d * t;
    let scale = [o, p, p0, p1, p2]
        .iter()
        .map(|v| v.abs().max_element())
        .fold(f64::MIN_POSITIVE, f64::max);
    let edges = [(p0, p1), (p1, p2), (p2, p0)];
    let inside = edges
        .iter()
        .all(|&(e0, e1)| (e1 - e0).cross(p - e0).dot(n) >= 0.0);
    let boundary = edges
        .iter()
        .map(|&(e0, e1)| {
            let e = e1 - e0;
            let s = ((p - e0).dot(e) / e.dot(e)).clamp(0.0, 1.0);
            (p - (e0 + e * s)).length()
        })
        .fold(f64::INFINITY, f64::min);
    Some((t, inside, boundary, scale))
}

/// How triangle `id` stands towards `ray` in f64.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Exact {
    /// Hit at `t` (inside, in range and facing, each within tolerance); `grazing` when
    /// rounding may decide it: the point lies within tolerance of the boundary or `t` of
    /// the range's ends.
    Hit { t: f64, grazing: bool },
    /// Missed by more than the tolerance.
    Miss,
}

fn exact(set: &TriangleSet, id: u32, ray: &TestRay) -> Exact {
    let Some((t, inside, boundary, scale)) = exact_hit(set, id, ray) else {
        return Exact::Miss;
    };
    let tolerance = RELATIVE_TOLERANCE * scale;
    let t_tolerance = tolerance / ray.dir.as_dvec3().length();
    let (t_min, t_max) = (ray.t_min as f64, ray.t_max as f64);
    if (!inside && boundary > tolerance) || !(t > t_min - t_tolerance && t < t_max + t_tolerance) {
        return Exact::Miss;
    }
    let [p0, p1, p2] = set.vertices()[id as usize].map(|p| p.as_dvec3());
    let front = (p1 - p0).cross(p2 - p0).dot(ray.dir.as_dvec3()) < 0.0;
    let culled = match ray.cull.culled_face(set.double_sided()[id as usize]) {
        CulledFace::Neither => false,
        CulledFace::Back => !front,
        CulledFace::Front => front,
    };
    if culled {
        return Exact::Miss;
    }
    let grazing = boundary <= tolerance
        || (t - t_min).abs() <= t_tolerance
        || (t - t_max).abs() <= t_tolerance;
    Exact::Hit { t, grazing }
}

/// The scene's triangles at `time`, deformed on the CPU, with their materials' sidedness:
/// what the CPU BVH traces to check a frame.
pub fn scene_triangle_set(scene: &Scene, time: f32) -> Result<TriangleSet, ReferenceError> {
    let triangles = scene.world_triangles(time);
    let double_sided: Vec<bool> = scene
        .geometry_at(time)
        .triangles
        .iter()
        .map(|t| {
            scene
                .materials
                .get(t.material as usize)
                .map_or(true, |m| m.double_sided)
        })
        .collect();
    TriangleSet::new(&triangles, &double_sided)
}

/// Checks one ray's GPU result against the reference under the rule of this module.
pub fn check_hit(
    set: &TriangleSet,
    ray: &TestRay,
    got: &RayHit,
    want: &RayHit,
) -> Result<(), String> {
    if got.triangle == want.triangle {
        if !got.is_hit() {
            return Ok(());
        }
        let one = 1.0f32.to_bits();
        let bary = |a: f32, b: f32| (a - b).abs() <= f32::from_bits(one + BARYCENTRIC_ULPS) - 1.0;
        if ulps(got.t, want.t) <= T_ULPS && bary(got.u, want.u) && bary(got.v, want.v) {
            return Ok(());
        }
        return Err(format!(
            "same triangle, beyond the ulp bounds: GPU {got:?}, CPU {want:?}"
        ));
    }
    let side = |h: &RayHit| h.is_hit().then(|| exact(set, h.triangle, ray));
    match (side(got), side(want)) {
        (Some(Exact::Miss), _) => Err(format!(
            "GPU's triangle is not hit in f64: GPU {got:?}, CPU {want:?}"
        )),
        (_, Some(Exact::Miss)) => Err(format!(
            "CPU's triangle is not hit in f64: GPU {got:?}, CPU {want:?}"
        )),
        (Some(Exact::Hit { t: tg, grazing: gg }), Some(Exact::Hit { t: tw, grazing: gw })) => {
            let length = ray.dir.as_dvec3().length();
            let scale = exact_hit(set, got.triangle, ray).map_or(1.0, |e| e.3);
            let equal = (tg - tw).abs() * length <= RELATIVE_TOLERANCE * scale;
            // The nearer one was missed by the other side: it must be a graze.
            if equal || (tg > tw && gw) || (tw > tg && gg) {
                Ok(())
            } else {
                Err(format!("different triangles at different depths (f64 t {tg} vs {tw}): GPU {got:?}, CPU {want:?}"))
            }
        }
        (Some(Exact::Hit { grazing, .. }), None) | (None, Some(Exact::Hit { grazing, .. })) => {
            if grazing {
                Ok(())
            } else {
                Err(format!(
                    "one side misses a triangle the ray does not graze: GPU {got:?}, CPU {want:?}"
                ))
            }
        }
        (None, None) => unreachable!("different triangles, so at least one side hit"),
    }
}

/// Checks a pixel's `prim` and `depth` AOVs (no barycentrics) against the reference hit: the
/// same triangle at a depth within 1e-4 relative, or another triangle only as a tie verified in
/// f64 ([`check_hit`]).
pub fn check_pixel(
    set: &TriangleSet,
    ray: &TestRay,
    prim: u32,
    depth: f32,
    want: &RayHit,
) -> Result<(), String> {
    if prim != want.triangle {
        let got = RayHit {
            t: depth,
            triangle: prim,
            u: 0.0,
            v: 0.0,
        };
        return check_hit(set, ray, &got, want);
    }
    if want.is_hit() && (depth - want.t).abs() > 1e-4 * want.t {
        return Err(format!("t {depth} vs CPU {}", want.t));
    }
    Ok(())
}

/// Asserts that every ray's GPU hit agrees with the reference (see the module docs), and
/// on a bit-exact adapter that the bits are equal; returns the number of verified ties.
pub fn assert_hits_agree(
    what: &str,
    set: &TriangleSet,
    rays: impl Fn(usize) -> TestRay,
    got: &[RayHit],
    want: &[RayHit],
) -> usize {
    assert_eq!(got.len(), want.len(), "{what}: result counts");
    let exact = bit_exact_adapter();
    let mut ties = 0;
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        if exact {
            assert_eq!(
                hit_bits(g),
                hit_bits(w),
                "{what}: ray {i} not bit-identical on a bit-exact adapter: GPU {g:?}, CPU {w:?}"
            );
        }
        if let Err(e) = check_hit(set, &rays(i), g, w) {
            panic!("{what}: ray {i}: {e}");
        }
        ties += usize::from(g.triangle != w.triangle);
    }
    ties
}

/// The four words of a hit, for bit comparisons.
pub fn hit_bits(h: &RayHit) -> [u32; 4] {
    [h.t.to_bits(), h.triangle, h.u.to_bits(), h.v.to_bits()]
}
