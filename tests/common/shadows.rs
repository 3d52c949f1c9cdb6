//! The shadow mask of a rendered frame against the CPU BVH's any-hit
//! (`gridrt::internals::reference::shadow`), whatever traced it: per pixel and light, the GPU's mask bit
//! must equal the reference's "the light reaches the point and nothing occludes it".
//!
//! Tolerance rule: a pixel may differ only when it is a tie, verified in f64 from the
//! reference's own ray: the ray passes within 2^-16 (barycentric units) of an edge or vertex
//! of a triangle it may hit, or the hit lies within 2^-16 of the ray's ends (t = 0 or
//! t_max), or the point is within 2^-16 of the light's reach boundary (its side, range or
//! cone). Ties must stay under 1% of the lit pixels.
#![allow(dead_code)]

use glam::{DVec3, Vec3};
use gridrt::internals::camera_grid::Projection;
use gridrt::internals::reference::shadow::{light_visible, shadow_ray, ShadowRay, SHADOW_T_MAX};
use gridrt::internals::reference::Bvh;
use gridrt::render::Frame;
use gridrt::scene::{GpuLight, Scene};

const TIE: f64 = 1.0 / 65536.0;

/// What [`check_shadows`] counted.
pub struct ShadowCounts {
    /// (pixel, light) pairs the reference lights.
    pub lit: usize,
    /// (pixel, light) pairs that cast a shadow ray but are occluded.
    pub shadowed: usize,
}

pub fn f64v(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

/// Whether the reference's ray is a tie (see the module docs) against `set`.
pub fn is_tie(set: &[[Vec3; 3]], ray: &ShadowRay) -> bool {
    let o = f64v(ray.origin);
    let d = f64v(ray.to_light);
    set.iter().any(|tri| {
        let [a, b, c] = tri.map(f64v);
        let (e1, e2) = (b - a, c - a);
        let p = d.cross(e2);
        let det = e1.dot(p);
        if det.abs() < 1e-300 {
            return false;
        }
        let s = o - a;
        let u = s.dot(p) / det;
        let q = s.cross(e1);
        let v = d.dot(q) / det;
        let t = e2.dot(q) / det;
        let w = 1.0 - u - v;
        let inside = u >= -TIE && v >= -TIE && w >= -TIE;
        let near_edge = u.abs() <= TIE || v.abs() <= TIE || w.abs() <= TIE;
        let in_range = t > -TIE && t < f64::from(SHADOW_T_MAX) + TIE;
        let near_end = t.abs() <= TIE || (t - f64::from(SHADOW_T_MAX)).abs() <= TIE;
        inside && ((near_edge && in_range) || near_end)
    })
}

/// Whether the point is within the tie tolerance of the light's reach boundary.
pub fn reach_tie(corners: [Vec3; 3], u: f32, v: f32, light: &GpuLight) -> bool {
    let [a, b, c] = corners.map(f64v);
    let point = a + (b - a) * f64::from(u) + (c - a) * f64::from(v);
    let n = (b - a).cross(c - a).normalize();
    let to_light = (DVec3::from(light.position.map(f64::from)) - point).normalize();
    let distance = (DVec3::from(light.position.map(f64::from)) - point).length();
    let cone = -DVec3::from(light.direction.map(f64::from)).dot(to_light);
    n.dot(to_light).abs() <= TIE
        || (light.range > 0.0 && (distance / f64::from(light.range) - 1.0).abs() <= TIE)
        || (light.kind == GpuLight::SPOT && (cone - f64::from(light.cos_outer)).abs() <= TIE)
}

/// Compares every pixel's and light's visibility in `frame` (of `scene` at time 0, the
/// scene's camera) with the reference, and each light's ray count with the reference's (a
/// frame rendered in one piece: in tiles, edge tiles also count their pixels past the
/// image).
pub fn check_shadows(name: &str, scene: &Scene, frame: &Frame) -> ShadowCounts {
    let (width, height) = (frame.width, frame.height);
    let time = frame.stats.time;
    let triangles = scene.world_triangles(time);
    let set = super::hits::scene_triangle_set(scene, time).unwrap();
    let bvh = Bvh::build(&set);
    let inputs = scene.frame_inputs(time);
    let lights: Vec<GpuLight> = inputs.lights.iter().map(|l| l.to_gpu()).collect();
    let projection = inputs
        .camera
        .with_resolution(width, height)
        .projection()
        .unwrap();
    let (mut lit, mut shadowed, mut ties) = (0, 0, 0);
    // Per light: the pixels the reference casts a ray from, and those within a reach tie.
    let mut rays = vec![0u32; lights.len()];
    let mut reach_ties = vec![0u32; lights.len()];
    for y in 0..height {
        for x in 0..width {
            let pixel = (y * width + x) as usize;
            let prim = frame.aovs.prim[pixel];
            let view = projection.pixel_ray(x, y);
            for (index, light) in lights.iter().enumerate() {
                let got = frame.aovs.light_sees(pixel, index as u32);
                if prim == u32::MAX {
                    assert!(
                        !got,
                        "{name}: pixel {x},{y} misses but light {index} sees it"
                    );
                    continue;
                }
                let corners = triangles[prim as usize];
                let [u, v] = frame.aovs.barycentric[pixel];
                let ray = shadow_ray(corners, u, v, view, light);
                rays[index] += u32::from(ray.is_some());
                reach_ties[index] += u32::from(reach_tie(corners, u, v, light));
                let want = ray.is_some_and(|r| light_visible(&bvh, &r));
                lit += usize::from(want);
                shadowed += usize::from(ray.is_some() && !want);
                if got != want {
                    let tie = reach_tie(corners, u, v, light)
                        || ray.is_some_and(|r| is_tie(&triangles, &r));
                    assert!(
                        tie,
                        "{name}: pixel {x},{y} light {index}: GPU sees {got}, reference {want}, \
                         and the ray is no tie"
                    );
                    ties += 1;
                }
            }
        }
    }
    assert!(ties * 100 <= lit.max(1), "{name}: {ties} ties of {lit} lit");
    // The rays the frame cast: those of this frame's points, none left from another.
    assert_eq!(
        frame.stats.lights.len(),
        lights.len(),
        "{name}: light stats"
    );
    for (index, stats) in frame.stats.lights.iter().enumerate() {
        assert!(
            stats.shadow_rays.abs_diff(rays[index]) <= reach_ties[index],
            "{name}: light {index} cast {} shadow rays, the reference {} ({} reach ties)",
            stats.shadow_rays,
            rays[index],
            reach_ties[index]
        );
    }
    let counted: u32 = frame.aovs.shadow.iter().sum();
    let bits: usize = (0..(width * height) as usize)
        .map(|p| {
            (0..lights.len() as u32)
                .filter(|&l| frame.aovs.light_sees(p, l))
                .count()
        })
        .sum();
    assert_eq!(
        counted as usize, bits,
        "{name}: the shadow AOV counts the mask bits"
    );
    ShadowCounts { lit, shadowed }
}
