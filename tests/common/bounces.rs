//! The bounce1 AOV against the CPU: every pixel's first secondary ray, rebuilt by the CPU
//! mirror (`secondary::cpu::children_of`) from the GPU's primary hit, traced by the CPU BVH.

use glam::Vec3;
use gridrt::internals::camera_grid::Projection;
use gridrt::internals::reference::shadow::{surface_point, unit_normal};
use gridrt::internals::reference::{Bvh, CullMode, RayHit, TriangleSet};
use gridrt::internals::secondary::cpu::{children_of, SurfaceSample};
use gridrt::render::Frame;
use gridrt::scene::Scene;

use super::hits::TestRay;

/// The surface of pixel `pixel`'s primary hit as the GPU shaded it: its point from the CPU's
/// corners, the GPU's shading normal (the normal AOV), the geometric normal facing the ray.
fn surface(
    scene: &Scene,
    corners: [Vec3; 3],
    frame: &Frame,
    pixel: usize,
    view: Vec3,
) -> SurfaceSample {
    let prim = frame.aovs.prim[pixel];
    let material = &scene.materials[scene.geometry.triangles[prim as usize].material as usize];
    let [u, v] = frame.aovs.barycentric[pixel];
    let geometric = unit_normal(corners);
    let front = geometric.dot(view) <= 0.0;
    SurfaceSample {
        point: surface_point(corners, u, v),
        normal: Vec3::from(frame.aovs.normal[pixel]),
        facing: if front { geometric } else { -geometric },
        front,
        mirror: material.mirror.map(|m| m.clamp(0.0, 1.0)),
        transmission: material.transmission.clamp(0.0, 1.0),
        ior: material.ior,
    }
}

/// Checks every pixel's bounce1 AOV of `frame` (of `scene` at its time, the scene's camera)
/// against `bvh`'s trace of the first child the CPU mirror spawns from the GPU's primary
/// hit, one ray at a time by `check` (`hits::check_hit` or a caller's variant); `set` holds
/// the scene's triangles, all double-sided. Returns the pixels with a secondary ray.
pub fn check_bounce1(
    scene: &Scene,
    frame: &Frame,
    set: &TriangleSet,
    bvh: &Bvh,
    check: impl Fn(&TriangleSet, &TestRay, &RayHit, &RayHit) -> Result<(), String>,
) -> Result<usize, String> {
    let (width, height) = (frame.width, frame.height);
    let triangles = set.vertices();
    let projection = scene
        .frame_inputs(frame.stats.time)
        .camera
        .with_resolution(width, height)
        .projection()
        .map_err(|e| format!("projection: {e}"))?;
    let mut with_rays = 0;
    for pixel in 0..(width * height) as usize {
        let (x, y) = (pixel as u32 % width, pixel as u32 / width);
        let got_prim = frame.aovs.bounce1_prim[pixel];
        let got_depth = frame.aovs.bounce1_depth[pixel];
        let prim = frame.aovs.prim[pixel];
        let no_ray = |why: &str| {
            if (got_prim, got_depth) == (u32::MAX, f32::INFINITY) {
                Ok(())
            } else {
                Err(format!(
                    "pixel {x},{y} ({why}) has a secondary ray: {got_prim} at {got_depth}"
                ))
            }
        };
        if prim == u32::MAX {
            no_ray("primary miss")?;
            continue;
        }
        let d = projection.pixel_ray(x, y);
        let view = d / (d.x * d.x + d.y * d.y + d.z * d.z).sqrt();
        let s = surface(scene, triangles[prim as usize], frame, pixel, view);
        let children = children_of(view, [1.0; 3], &s);
        let Some(first) = children.first() else {
            no_ray("no mirror, no transmission")?;
            continue;
        };
        with_rays += 1;
        let ray = TestRay {
            origin: Vec3::from(first.ray.origin),
            dir: Vec3::from(first.ray.direction),
            t_min: 0.0,
            t_max: f32::INFINITY,
            cull: CullMode::None,
        };
        let want = bvh.closest_hit(ray.origin, ray.dir, 0.0, f32::INFINITY, CullMode::None);
        // The AOV has no barycentrics: a same-triangle hit is compared by its distance.
        let got = RayHit {
            t: got_depth,
            triangle: got_prim,
            u: want.u,
            v: want.v,
        };
        check(set, &ray, &got, &want)
            .map_err(|e| format!("bounce1 of pixel {x},{y} (ray {ray:?}): {e}"))?;
    }
    Ok(with_rays)
}
