//! The GPU camera grid against the CPU model (`CameraGrid`) and the BVH, on lavapipe (or any
//! adapter): hits bit for bit, per-pixel test counts, the pair and cell buffers, counters,
//! overflow and regrowth. Output buffers are filled with garbage before every frame.

mod common;

use common::*;
use glam::Vec3;
use gridrt::camera_grid::{
    CameraGrid, GpuCameraGrid, GpuGridConfig, GpuTriangles, GridParams, PinholeProjection,
    SliceSpacing, TraceOutput,
};
use gridrt::reference::{Bvh, CullMode, RayHit, TriangleSet};
use rand::Rng;

const NEAR_CLIP: f32 = 1e-3;

fn params(tile_size: u32, slice_count: u32, spacing: SliceSpacing) -> GridParams {
    GridParams {
        tile_size,
        slice_count,
        spacing,
        near_clip: NEAR_CLIP,
    }
}

fn camera(eye: Vec3, target: Vec3, width: u32, height: u32) -> PinholeProjection {
    PinholeProjection::look_at(eye, target, Vec3::Y, 60f32.to_radians(), width, height).unwrap()
}

fn random_soup(seed: u64, count: usize, size: f32) -> TriangleSet {
    let mut r = rng(seed);
    let mut point = |scale: f32| {
        Vec3::new(
            r.random_range(-scale..=scale),
            r.random_range(-scale..=scale),
            r.random_range(-scale..=scale),
        )
    };
    let triangles: Vec<[Vec3; 3]> = (0..count)
        .map(|_| {
            let c = point(1.0);
            [c + point(size), c + point(size), c + point(size)]
        })
        .collect();
    let flags: Vec<bool> = (0..count).map(|i| i % 2 == 0).collect();
    TriangleSet::new(&triangles, &flags).unwrap()
}

/// A closed sphere of 20 * 4^subdivisions outward-facing (counter-clockwise) triangles.
fn icosphere(centre: Vec3, radius: f32, subdivisions: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let v = [
        Vec3::new(-1.0, t, 0.0),
        Vec3::new(1.0, t, 0.0),
        Vec3::new(-1.0, -t, 0.0),
        Vec3::new(1.0, -t, 0.0),
        Vec3::new(0.0, -1.0, t),
        Vec3::new(0.0, 1.0, t),
        Vec3::new(0.0, -1.0, -t),
        Vec3::new(0.0, 1.0, -t),
        Vec3::new(t, 0.0, -1.0),
        Vec3::new(t, 0.0, 1.0),
        Vec3::new(-t, 0.0, -1.0),
        Vec3::new(-t, 0.0, 1.0),
    ];
    let faces = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = faces.iter().map(|f| f.map(|i| v[i].normalize())).collect();
    for _ in 0..subdivisions {
        tris = tris
            .iter()
            .flat_map(|[a, b, c]| {
                let (ab, bc, ca) = (
                    ((*a + *b) * 0.5).normalize(),
                    ((*b + *c) * 0.5).normalize(),
                    ((*c + *a) * 0.5).normalize(),
                );
                [[*a, ab, ca], [ab, *b, bc], [ca, bc, *c], [ab, bc, ca]]
            })
            .collect();
    }
    tris.iter()
        .map(|tri| tri.map(|p| centre + p * radius))
        .collect()
}

fn set_of(triangles: &[[Vec3; 3]], double_sided: bool) -> TriangleSet {
    TriangleSet::new(triangles, &vec![double_sided; triangles.len()]).unwrap()
}

/// Overwrites every byte of `buffer` with seeded garbage.
fn fill_garbage(buffer: &wgpu::Buffer, seed: u64) {
    let words = random_u32(seed, (buffer.size() / 4) as usize, 0);
    gpu()
        .queue
        .write_buffer(buffer, 0, bytemuck::cast_slice(&words));
}

fn grid_for(width: u32, height: u32, params: GridParams, tiles_per_group: u32) -> GpuCameraGrid {
    GpuCameraGrid::new(
        gpu(),
        GpuGridConfig {
            width,
            height,
            params,
            tiles_per_group,
            triangle_capacity: 1024,
            pair_capacity: 4096,
        },
    )
    .unwrap()
}

/// One frame on the GPU (garbage in every output first), growing and redoing on overflow.
fn gpu_frame(grid: &mut GpuCameraGrid, camera: &PinholeProjection, set: &TriangleSet) -> u32 {
    let gpu = gpu();
    let triangles = GpuTriangles::upload(gpu, set).unwrap();
    grid.set_projection(gpu, &(*camera).into()).unwrap();
    let mut redone = 0;
    loop {
        for (i, b) in [
            grid.hits(),
            grid.triangles_tested(),
            grid.cell_ranges(),
            grid.pair_keys(),
            grid.pair_triangles(),
            grid.counters(),
        ]
        .into_iter()
        .enumerate()
        {
            fill_garbage(b, 17 + i as u64 + u64::from(redone));
        }
        run_pass(|pass| grid.record_frame(gpu, pass, triangles.inputs()).unwrap());
        if !grid.grow_if_overflowed(gpu).unwrap() {
            return redone;
        }
        redone += 1;
    }
}

fn hit_bits(h: &RayHit) -> [u32; 4] {
    [h.t.to_bits(), h.triangle, h.u.to_bits(), h.v.to_bits()]
}

fn assert_same_trace(what: &str, got: &TraceOutput, want: &TraceOutput, width: u32) {
    for (i, (g, w)) in got.hits.iter().zip(&want.hits).enumerate() {
        assert_eq!(
            hit_bits(g),
            hit_bits(w),
            "{what}: pixel ({}, {}): GPU {g:?}, CPU {w:?}",
            i as u32 % width,
            i as u32 / width
        );
    }
    assert_eq!(got.hits.len(), want.hits.len());
    if let Some((i, g, w)) = first_mismatch(&got.triangles_tested, &want.triangles_tested) {
        panic!("{what}: triangles tested at pixel {i}: GPU {g}, CPU {w}");
    }
}

/// The BVH's closest hit per pixel (the CPU model is bit-identical to it).
fn assert_matches_bvh(
    what: &str,
    got: &TraceOutput,
    camera: &PinholeProjection,
    set: &TriangleSet,
) {
    use gridrt::camera_grid::Projection;
    let bvh = Bvh::build(set);
    let grid_t_min = |dir: Vec3| NEAR_CLIP / camera.depth_per_unit_t(dir);
    for y in 0..camera.height() {
        for x in 0..camera.width() {
            let dir = camera.pixel_ray(x, y);
            let want = bvh.closest_hit(
                camera.eye(),
                dir,
                grid_t_min(dir),
                f32::INFINITY,
                CullMode::SingleSidedBackFaces,
            );
            let g = got.hits[(y * camera.width() + x) as usize];
            assert_eq!(hit_bits(&g), hit_bits(&want), "{what}: pixel ({x}, {y})");
        }
    }
}

/// Builds and traces on the GPU and the CPU model; compares hits, test counts, counters and
/// (for uniform spacing) the pair and cell buffers.
fn check_scene(
    what: &str,
    camera: &PinholeProjection,
    set: &TriangleSet,
    params: GridParams,
    tiles_per_group: u32,
) -> TraceOutput {
    use gridrt::camera_grid::Projection;
    let gpu = gpu();
    let (width, height) = (camera.width(), camera.height());
    let mut grid = grid_for(width, height, params, tiles_per_group);
    gpu_frame(&mut grid, camera, set);
    let cpu = CameraGrid::build(*camera, set, params).unwrap();
    let got = grid.read_trace(gpu).unwrap();
    assert_same_trace(what, &got, &cpu.trace(), width);
    let stats = grid.read_stats(gpu).unwrap();
    assert_eq!(stats, cpu.stats(), "{what}: counters");
    if params.spacing == SliceSpacing::Uniform {
        let n = stats.pairs as usize;
        let keys = read_u32(grid.pair_keys(), n);
        let triangles = read_u32(grid.pair_triangles(), n);
        let want: Vec<(u32, u32)> = cpu.pairs().iter().map(|p| (p.key, p.triangle)).collect();
        let got_pairs: Vec<(u32, u32)> = keys.into_iter().zip(triangles).collect();
        assert!(got_pairs == want, "{what}: sorted pairs differ");
        let ranges = read_u32(grid.cell_ranges(), 2 * cpu.cell_ranges().len());
        let want: Vec<u32> = cpu
            .cell_ranges()
            .iter()
            .flat_map(|r| [r.start, r.end])
            .collect();
        if let Some((i, g, w)) = first_mismatch(&ranges, &want) {
            panic!("{what}: cell range word {i}: GPU {g}, CPU {w}");
        }
    }
    got
}

#[test]
fn random_soups_match_the_cpu_model_and_the_bvh() {
    for (seed, count, size) in [(1u64, 300usize, 0.3f32), (2, 2000, 0.08), (3, 50, 1.0)] {
        let set = random_soup(seed, count, size);
        let cam = camera(Vec3::new(0.3, 0.5, 3.5), Vec3::ZERO, 64, 48);
        let what = format!("soup {seed}");
        let got = check_scene(&what, &cam, &set, params(8, 16, SliceSpacing::Uniform), 1);
        assert_matches_bvh(&what, &got, &cam, &set);
        assert!(
            got.hits.iter().filter(|h| h.is_hit()).count() > 100,
            "{what}: scene is seen"
        );
    }
}
