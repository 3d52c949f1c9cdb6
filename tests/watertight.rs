//! Rays aimed exactly at the shared edges and vertices of closed tessellated meshes (sphere,
//! torus, subdivided cube), from many directions and distances, near and far from the origin:
//! not one may slip through (issue: rays passed between neighbouring triangles with the
//! earlier Woop unit-triangle test). The CPU reference checks the test itself on every edge
//! and vertex; the GPU camera grid, which mirrors it, is checked on views aimed at vertices
//! and edges and on whole images against the BVH.

mod common;

use common::hits::{assert_hits_agree, pixel_test_ray, TestRay};
use common::*;
use glam::Vec3;
use gridrt::internals::camera_grid::{
    CameraGrid, GpuCameraGrid, GpuGridConfig, GpuTriangles, GridParams, PinholeProjection,
    SliceSpacing,
};
use gridrt::internals::reference::shapes::{icosphere, subdivided_cube, torus};
use gridrt::internals::reference::{Bvh, CullMode, RayHit, TriangleSet};
use rand::Rng;
use std::collections::HashMap;

const NEAR_CLIP: f32 = 1e-3;

/// The meshes, each at the origin and far from it (where coordinates have few bits left
/// below the mesh's size).
fn meshes() -> Vec<(String, Vec<[Vec3; 3]>, f32)> {
    let mut out = Vec::new();
    for centre in [
        Vec3::ZERO,
        Vec3::new(1000.0, -250.0, 40.0),
        Vec3::new(-3.0e4, 2.0e4, 1.0e4),
    ] {
        out.push((
            format!("icosphere at {centre}"),
            icosphere(centre, 1.0, 3),
            1.0,
        ));
        out.push((
            format!("torus at {centre}"),
            torus(centre, 1.0, 0.35, 32, 16),
            1.35,
        ));
        out.push((
            format!("cube at {centre}"),
            subdivided_cube(centre, 0.8, 6),
            1.4,
        ));
    }
    out
}

/// Every vertex, edge midpoint and edge third of the mesh (computed in f32, so they lie on
/// the edge only up to rounding: a ray through them must still hit one of its triangles),
/// each with the unit normals of the faces that meet there.
fn targets(tris: &[[Vec3; 3]]) -> Vec<(Vec3, Vec<Vec3>)> {
    let key = |p: Vec3| p.to_array().map(f32::to_bits);
    let mut faces_at: HashMap<[u32; 3], Vec<usize>> = HashMap::new();
    for (i, t) in tris.iter().enumerate() {
        for p in t {
            faces_at.entry(key(*p)).or_default().push(i);
        }
    }
    let normal = |i: usize| {
        let t = tris[i];
        (t[1] - t[0]).cross(t[2] - t[0]).normalize()
    };
    let mut out = Vec::new();
    for t in tris {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let at_a = &faces_at[&key(a)];
            let at_edge: Vec<usize> = at_a
                .iter()
                .copied()
                .filter(|i| faces_at[&key(b)].contains(i))
                .collect();
            out.push((a, at_a.iter().map(|&i| normal(i)).collect()));
            let edge_normals: Vec<Vec3> = at_edge.iter().map(|&i| normal(i)).collect();
            out.push((a + (b - a) * 0.5, edge_normals.clone()));
            out.push((a + (b - a) * (1.0 / 3.0), edge_normals));
        }
    }
    out
}

/// A random direction that crosses every face in `normals` from the front at more than
/// ~12 degrees, so the ray enters the solid at the target rather than grazing it.
fn entering_direction(rng: &mut impl Rng, normals: &[Vec3]) -> Option<Vec3> {
    let inward = -normals.iter().fold(Vec3::ZERO, |s, n| s + *n).normalize();
    (0..32).find_map(|_| {
        let jitter = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let d = (inward + jitter * 0.8).normalize();
        normals.iter().all(|n| d.dot(*n) < -0.2).then_some(d)
    })
}

#[test]
fn cpu_rays_at_edges_and_vertices_never_slip_through() {
    let mut rng = rng(7);
    let mut rays = 0;
    for (name, tris, size) in meshes() {
        let set = TriangleSet::new(&tris, &vec![false; tris.len()]).unwrap();
        let bvh = Bvh::build(&set);
        for (target, normals) in targets(&tris) {
            let Some(d) = entering_direction(&mut rng, &normals) else {
                continue;
            };
            let distance = size * [0.05, 1.0, 30.0, 2000.0][rays % 4];
            let o = target - d * distance;
            let dir = (target - o) * [1.0, 0.01, 300.0][rays % 3];
            let hit = bvh.closest_hit(o, dir, 0.0, f32::INFINITY, CullMode::None);
            assert!(
                hit.is_hit(),
                "{name}: ray from {o} towards {target} slips through"
            );
            // It reaches the surface no later than the target, up to the rounding of the
            // target (on an edge only within an ulp of its coordinates) and of `dir`, a few
            // ulps of the coordinates' magnitude.
            let t_target = (target - o).length() / dir.length();
            let ulp = target.abs().max(o.abs()).max_element() * f32::EPSILON;
            let slack = 1e-4 * t_target + 16.0 * ulp / dir.length();
            assert!(
                hit.t <= t_target + slack,
                "{name}: ray from {o} towards {target} hits first at t = {} > {t_target}",
                hit.t
            );
            rays += 1;
        }
    }
    assert!(rays > 60_000, "{rays} rays");
}

const PARAMS: GridParams = GridParams {
    tile_size: 8,
    slice_count: 8,
    spacing: SliceSpacing::Uniform,
    near_clip: NEAR_CLIP,
};

fn grid(width: u32, height: u32) -> GpuCameraGrid {
    let config = GpuGridConfig {
        params: PARAMS,
        ..GpuGridConfig::new(width, height, NEAR_CLIP, 1 << 14)
    };
    GpuCameraGrid::new(gpu(), config).unwrap()
}

/// Builds and traces `set` as seen by `camera` on the GPU (growing and redoing on overflow).
fn trace(grid: &mut GpuCameraGrid, camera: &PinholeProjection, set: &TriangleSet) -> Vec<RayHit> {
    let gpu = gpu();
    let triangles = GpuTriangles::upload(gpu, set).unwrap();
    grid.set_projection(gpu, &(*camera).into()).unwrap();
    loop {
        run_pass(|pass| grid.record_frame(gpu, pass, triangles.inputs()).unwrap());
        if !grid.grow_if_overflowed(gpu).unwrap() {
            return grid.read_trace(gpu).unwrap().hits;
        }
    }
}

#[test]
fn gpu_centre_pixels_aimed_at_vertices_and_edges_hit() {
    // An odd image's centre pixel looks along the view axis, through the target.
    let mut grid = grid(17, 17);
    let mut rng = rng(11);
    for (name, tris, size) in meshes() {
        let set = TriangleSet::new(&tris, &vec![false; tris.len()]).unwrap();
        let all = targets(&tris);
        let mut views = 0;
        while views < 4 {
            let (target, normals) = &all[rng.random_range(0..all.len())];
            let Some(d) = entering_direction(&mut rng, normals) else {
                continue;
            };
            views += 1;
            let eye = *target - d * size * rng.random_range(1.5..40.0);
            let camera =
                PinholeProjection::look_at(eye, *target, Vec3::new(0.3, 1.0, 0.1), 0.2, 17, 17)
                    .unwrap();
            let hits = trace(&mut grid, &camera, &set);
            assert!(
                hits[8 * 17 + 8].is_hit(),
                "{name}: the ray from {eye} at {target} slips through"
            );
            let cpu = CameraGrid::build(camera, &set, PARAMS).unwrap().trace();
            assert_hits_agree(
                &name,
                &set,
                |i| pixel_test_ray(&camera, NEAR_CLIP, i),
                &hits,
                &cpu.hits,
            );
        }
    }
}

#[test]
fn gpu_images_of_closed_meshes_match_the_bvh() {
    let mut grid = grid(96, 80);
    for (name, tris, size) in meshes() {
        let set = TriangleSet::new(&tris, &vec![false; tris.len()]).unwrap();
        let bvh = Bvh::build(&set);
        let centre =
            tris.iter().flatten().fold(Vec3::ZERO, |s, p| s + *p) / (3 * tris.len()) as f32;
        for offset in [Vec3::new(0.3, 0.4, 3.0), Vec3::new(-2.5, 1.0, -0.7)] {
            let camera =
                PinholeProjection::look_at(centre + offset * size, centre, Vec3::Y, 1.0, 96, 80)
                    .unwrap();
            let hits = trace(&mut grid, &camera, &set);
            let want: Vec<RayHit> = (0..hits.len())
                .map(|i| {
                    let r = pixel_test_ray(&camera, NEAR_CLIP, i);
                    bvh.closest_hit(r.origin, r.dir, r.t_min, r.t_max, r.cull)
                })
                .collect();
            assert_hits_agree(
                &name,
                &set,
                |i| pixel_test_ray(&camera, NEAR_CLIP, i),
                &hits,
                &want,
            );
            assert!(
                hits.iter().filter(|h| h.is_hit()).count() > 500,
                "{name}: in view"
            );
        }
    }
}

#[test]
fn the_comparison_rule_rejects_wrong_hits() {
    // The rule of `common::hits` must fail for a wrong triangle, a missed solid hit and a
    // distance off by more than the ulp bound.
    let tris = [
        [
            Vec3::new(-1.0, -1.0, -2.0),
            Vec3::new(1.0, -1.0, -2.0),
            Vec3::new(0.0, 1.0, -2.0),
        ],
        [
            Vec3::new(-1.0, -1.0, -3.0),
            Vec3::new(1.0, -1.0, -3.0),
            Vec3::new(0.0, 1.0, -3.0),
        ],
    ];
    let set = TriangleSet::new(&tris, &[false, false]).unwrap();
    let ray = TestRay {
        origin: Vec3::ZERO,
        dir: -Vec3::Z,
        t_min: 0.0,
        t_max: f32::INFINITY,
        cull: CullMode::None,
    };
    let bvh = Bvh::build(&set);
    let want = bvh.closest_hit(ray.origin, ray.dir, 0.0, f32::INFINITY, CullMode::None);
    assert_eq!(want.triangle, 0);
    let check = |got: RayHit| common::hits::check_hit(&set, &ray, &got, &want);
    assert!(check(want).is_ok());
    assert!(check(RayHit::MISS).is_err(), "a solid hit missed");
    let far = bvh.closest_hit(ray.origin, ray.dir, 2.5, f32::INFINITY, CullMode::None);
    assert!(check(far).is_err(), "the farther triangle");
    let off = RayHit {
        t: want.t * 1.001,
        ..want
    };
    assert!(check(off).is_err(), "t beyond the ulp bound");
    let nudged = RayHit {
        t: f32::from_bits(want.t.to_bits() + 3),
        ..want
    };
    assert!(check(nudged).is_ok(), "t within the ulp bound");
}
