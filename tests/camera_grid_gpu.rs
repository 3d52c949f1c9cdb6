//! The GPU camera grid against the CPU model (`CameraGrid`) and the BVH, on any adapter: hits
//! agree by the rule of `common::hits` (same triangle within ulps, or a tie verified in f64);
//! on a bit-exact adapter (lavapipe) also hits bit for bit, per-pixel test counts, the pair
//! and cell buffers and the counters. Overflow and regrowth; output buffers are filled with
//! garbage before every frame.

mod common;

use common::hits::{assert_hits_agree, bit_exact_adapter, hit_bits, pixel_test_ray};
use common::*;
use glam::Vec3;
use gridrt::internals::camera_grid::{
    CameraGrid, CameraGridError, GpuBruteForce, GpuCameraGrid, GpuGridConfig, GpuProjection,
    GpuTriangles, GridParams, PinholeProjection, Projection, SliceSpacing, TraceOutput,
    TraceVariant, WORK_ITEM_PAIRS,
};
use gridrt::internals::reference::{Bvh, RayHit, TriangleSet};
use gridrt::GpuError;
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

fn set_of(triangles: &[[Vec3; 3]], double_sided: bool) -> TriangleSet {
    TriangleSet::new(triangles, &vec![double_sided; triangles.len()]).unwrap()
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
            grid.pair_triangles(),
            grid.counters(),
            grid.slice_boundaries(),
            grid.depth_histogram(),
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

/// Hits agree (`common::hits`); on a bit-exact adapter also the per-pixel test counts.
fn assert_same_trace(
    what: &str,
    camera: &impl Projection,
    set: &TriangleSet,
    got: &TraceOutput,
    want: &TraceOutput,
) {
    assert_hits_agree(
        what,
        set,
        |i| pixel_test_ray(camera, NEAR_CLIP, i),
        &got.hits,
        &want.hits,
    );
    if bit_exact_adapter() {
        if let Some((i, g, w)) = first_mismatch(&got.triangles_tested, &want.triangles_tested) {
            panic!("{what}: triangles tested at pixel {i}: GPU {g}, CPU {w}");
        }
    }
}

/// The BVH's closest hit per pixel agrees with `got` (the CPU model is bit-identical to it).
fn assert_matches_bvh(
    what: &str,
    got: &TraceOutput,
    camera: &PinholeProjection,
    set: &TriangleSet,
) {
    let bvh = Bvh::build(set);
    let want: Vec<RayHit> = (0..got.hits.len())
        .map(|i| {
            let ray = pixel_test_ray(camera, NEAR_CLIP, i);
            bvh.closest_hit(ray.origin, ray.dir, ray.t_min, ray.t_max, ray.cull)
        })
        .collect();
    assert_hits_agree(
        what,
        set,
        |i| pixel_test_ray(camera, NEAR_CLIP, i),
        &got.hits,
        &want,
    );
}

/// Builds and traces on the GPU and the CPU model; compares hits, and for uniform and adaptive
/// spacing also test counts, counters, the pair and cell buffers and adaptive boundaries.
fn check_scene(
    what: &str,
    camera: &PinholeProjection,
    set: &TriangleSet,
    params: GridParams,
    tiles_per_group: u32,
) -> TraceOutput {
    use gridrt::internals::camera_grid::Projection;
    let gpu = gpu();
    let (width, height) = (camera.width(), camera.height());
    let mut grid = grid_for(width, height, params, tiles_per_group);
    gpu_frame(&mut grid, camera, set);
    let cpu = CameraGrid::build(*camera, set, params).unwrap();
    let got = grid.read_trace(gpu).unwrap();
    let want = cpu.trace();
    // The other trace variant on the same grid: the same outputs.
    let other = match grid.trace_variant() {
        TraceVariant::Staged => TraceVariant::Direct,
        TraceVariant::Direct => TraceVariant::Staged,
    };
    grid.set_trace_variant(gpu, other).unwrap();
    gpu_frame(&mut grid, camera, set);
    let got_other = grid.read_trace(gpu).unwrap();
    assert_hits_agree(
        &format!(
            "{what}, {} against {}",
            other.name(),
            grid.trace_variant().name()
        ),
        set,
        |i| pixel_test_ray(camera, NEAR_CLIP, i),
        &got_other.hits,
        &got.hits,
    );
    assert_eq!(
        got_other.triangles_tested, got.triangles_tested,
        "{what}: tests per pixel of the two trace variants"
    );
    if params.spacing == SliceSpacing::Geometric {
        // WGSL's `log` need not round like Rust's `ln`, so slices (and test counts) may
        // differ; the hits may not.
        assert_hits_agree(
            what,
            set,
            |i| pixel_test_ray(camera, NEAR_CLIP, i),
            &got.hits,
            &want.hits,
        );
        return got;
    }
    assert_same_trace(what, camera, set, &got, &want);
    if !bit_exact_adapter() {
        // Footprints are projected with divisions that other adapters round differently,
        // so the binning's integers are compared only where the floats are the CPU's.
        return got;
    }
    let stats = grid.read_stats(gpu).unwrap();
    assert_eq!(stats, cpu.stats(), "{what}: counters");
    if let Some(layout) = cpu
        .slice_layout()
        .filter(|_| params.spacing == SliceSpacing::Adaptive)
    {
        let got = read_u32(grid.slice_boundaries(), params.slice_count as usize + 1);
        let want: Vec<u32> = layout.boundaries().iter().map(|b| b.to_bits()).collect();
        if let Some((i, g, w)) = first_mismatch(&got, &want) {
            panic!("{what}: slice boundary {i}: GPU {g:#x}, CPU {w:#x}");
        }
    }
    {
        let ranges = read_u32(grid.cell_ranges(), 2 * cpu.cell_ranges().len());
        let want: Vec<u32> = cpu
            .cell_ranges()
            .iter()
            .flat_map(|r| [r.start, r.end])
            .collect();
        if let Some((i, g, w)) = first_mismatch(&ranges, &want) {
            panic!("{what}: cell range word {i}: GPU {g}, CPU {w}");
        }
        let got_pairs = read_cell_pairs(&grid, cpu.cell_ranges().len(), cpu.pairs().len(), true);
        let want: Vec<(u32, u32)> = cpu.pairs().iter().map(|p| (p.key, p.triangle)).collect();
        assert!(got_pairs == want, "{what}: sorted pairs differ");
    }
    assert_tile_lists(what, &grid, &cpu, tiles_per_group);
    got
}

/// The GPU's lists of tiles with and without pairs (each in no fixed order) hold every tile
/// once, split as the CPU model's cells say; with `k` x `k` tiles a group, the list of groups
/// with pairs holds each such group once, and no other.
fn assert_tile_lists<P: Projection>(what: &str, grid: &GpuCameraGrid, cpu: &CameraGrid<P>, k: u32) {
    let dims = cpu.dims();
    let tiles = (dims.tiles_x() * dims.tiles_y()) as usize;
    let lens = read_u32(grid.tile_list_lens(), 3);
    assert_eq!(
        (lens[0] + lens[1]) as usize,
        tiles,
        "{what}: tile list lengths {lens:?}"
    );
    let listed = read_u32(grid.tile_lists(), 2 * tiles);
    let index = |i: usize| listed[2 * i + 1] * dims.tiles_x() + listed[2 * i];
    let mut occupied: Vec<u32> = (0..lens[0] as usize).map(index).collect();
    let mut empty: Vec<u32> = (lens[0] as usize..tiles).map(index).collect();
    occupied.sort_unstable();
    empty.sort_unstable();
    let slices = dims.slices() as usize;
    let (want_occupied, want_empty): (Vec<u32>, Vec<u32>) = (0..tiles as u32).partition(|&t| {
        let cells = &cpu.cell_ranges()[t as usize * slices..(t as usize + 1) * slices];
        cells.iter().any(|r| r.end > r.start)
    });
    assert!(occupied == want_occupied, "{what}: occupied tiles differ");
    assert!(empty == want_empty, "{what}: empty tiles differ");
    if k > 1 {
        let groups_x = dims.tiles_x().div_ceil(k);
        let groups_y = dims.tiles_y().div_ceil(k);
        let listed = read_u32(grid.group_lists(), 2 * (groups_x * groups_y) as usize);
        let mut got: Vec<u32> = (0..lens[2] as usize)
            .map(|i| listed[2 * i + 1] * groups_x + listed[2 * i])
            .collect();
        got.sort_unstable();
        let mut want: Vec<u32> = want_occupied
            .iter()
            .map(|t| (t / dims.tiles_x() / k) * groups_x + (t % dims.tiles_x()) / k)
            .collect();
        want.sort_unstable();
        want.dedup();
        assert!(
            got == want,
            "{what}: occupied groups differ: {got:?} against {want:?}"
        );
    }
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

#[test]
fn sub_windows_match_the_cpu_model_and_the_whole_image() {
    use gridrt::internals::camera_grid::Projection;
    let set = random_soup(4, 600, 0.25);
    let whole = camera(Vec3::new(0.3, 0.5, 3.5), Vec3::ZERO, 64, 48);
    let whole_trace = check_scene("whole", &whole, &set, uniform_params(), 1);
    // Inside the image, at its corner, and reaching past its right and bottom edges.
    for (x0, y0, width, height) in [(24, 16, 29, 21), (0, 0, 16, 8), (40, 30, 32, 32)] {
        let window = whole.sub_window(x0, y0, width, height).unwrap();
        let what = format!("sub-window {width}x{height} at ({x0}, {y0})");
        let got = check_scene(&what, &window, &set, uniform_params(), 1);
        assert_matches_bvh(&what, &got, &window, &set);
        for y in 0..height.min(48 - y0) {
            for x in 0..width.min(64 - x0) {
                assert_eq!(
                    window.pixel_ray(x, y).to_array().map(f32::to_bits),
                    whole.pixel_ray(x0 + x, y0 + y).to_array().map(f32::to_bits),
                    "{what}: ray of pixel ({x}, {y})"
                );
                let (i, j) = ((y * width + x) as usize, ((y0 + y) * 64 + x0 + x) as usize);
                assert_hits_agree(
                    &what,
                    &set,
                    |_| pixel_test_ray(&whole, NEAR_CLIP, j),
                    &got.hits[i..=i],
                    &whole_trace.hits[j..=j],
                );
            }
        }
    }
}

fn uniform_params() -> GridParams {
    params(8, 16, SliceSpacing::Uniform)
}

#[test]
fn closed_mesh_from_outside_and_inside() {
    let sphere = gridrt::internals::reference::shapes::icosphere(Vec3::ZERO, 1.0, 3);
    let outside = camera(Vec3::new(0.4, 0.8, 3.0), Vec3::ZERO, 64, 64);
    let set = set_of(&sphere, false);
    let got = check_scene("sphere outside", &outside, &set, uniform_params(), 2);
    assert_matches_bvh("sphere outside", &got, &outside, &set);
    // From inside, a single-sided sphere shows only back faces: every ray misses.
    let inside = camera(Vec3::new(0.1, 0.2, 0.1), Vec3::new(1.0, 0.0, 0.3), 48, 48);
    let got = check_scene("sphere inside", &inside, &set, uniform_params(), 1);
    assert!(got.hits.iter().all(|h| !h.is_hit()));
    let double = set_of(&sphere, true);
    let got = check_scene(
        "double-sided sphere inside",
        &inside,
        &double,
        uniform_params(),
        2,
    );
    assert!(
        got.hits.iter().all(|h| h.is_hit()),
        "closed: every ray hits"
    );
    assert_matches_bvh("double-sided sphere inside", &got, &inside, &double);
}

#[test]
fn triangles_larger_than_the_screen_crossing_the_near_plane_and_behind_the_eye() {
    let eye = Vec3::new(0.0, 0.0, 2.0);
    let cam = camera(eye, Vec3::ZERO, 64, 40);
    let triangles = [
        // Far larger than the screen, in front.
        [
            Vec3::new(-50.0, -50.0, -1.0),
            Vec3::new(50.0, -50.0, -1.0),
            Vec3::new(0.0, 80.0, -1.0),
        ],
        // Crossing the near plane (one vertex behind the eye), tilted.
        [
            Vec3::new(-0.5, -0.3, 3.0),
            Vec3::new(0.6, -0.2, 0.5),
            Vec3::new(0.0, 0.5, 0.2),
        ],
        // Entirely behind the eye.
        [
            Vec3::new(-1.0, -1.0, 4.0),
            Vec3::new(1.0, -1.0, 4.0),
            Vec3::new(0.0, 1.0, 4.0),
        ],
        // Two vertices behind the eye, one far in front.
        [
            Vec3::new(-0.2, 0.1, 2.5),
            Vec3::new(0.3, -0.4, 2.2),
            Vec3::new(0.1, 0.0, -3.0),
        ],
    ];
    let set = set_of(&triangles, true);
    for tiles_per_group in [1, 2] {
        let got = check_scene(
            "large and clipped",
            &cam,
            &set,
            uniform_params(),
            tiles_per_group,
        );
        assert_matches_bvh("large and clipped", &got, &cam, &set);
        assert!(
            got.hits.iter().all(|h| h.is_hit()),
            "the big triangle fills the screen"
        );
    }
}

#[test]
fn camera_inside_the_scene_bounds() {
    let set = random_soup(11, 1500, 0.15);
    let cam = camera(
        Vec3::new(0.05, 0.02, 0.1),
        Vec3::new(-1.0, 0.3, -0.5),
        64,
        64,
    );
    let got = check_scene(
        "inside soup",
        &cam,
        &set,
        params(8, 32, SliceSpacing::Uniform),
        2,
    );
    assert_matches_bvh("inside soup", &got, &cam, &set);
}

#[test]
fn grazing_view_over_a_tessellated_floor() {
    let n = 40;
    let mut floor = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x0, z0) = (
                i as f32 / n as f32 * 8.0 - 4.0,
                j as f32 / n as f32 * 8.0 - 4.0,
            );
            let step = 8.0 / n as f32;
            let a = Vec3::new(x0, 0.0, z0);
            let b = Vec3::new(x0 + step, 0.0, z0);
            let c = Vec3::new(x0, 0.0, z0 + step);
            let d = Vec3::new(x0 + step, 0.0, z0 + step);
            floor.push([a, c, b]);
            floor.push([b, c, d]);
        }
    }
    let set = set_of(&floor, false);
    let cam = camera(
        Vec3::new(-3.9, 0.02, 3.9),
        Vec3::new(4.0, 0.0, -4.0),
        96,
        32,
    );
    let got = check_scene(
        "grazing floor",
        &cam,
        &set,
        params(8, 24, SliceSpacing::Uniform),
        2,
    );
    assert_matches_bvh("grazing floor", &got, &cam, &set);
    assert!(got.hits.iter().any(|h| h.is_hit()) && got.hits.iter().any(|h| !h.is_hit()));
}

#[test]
fn repeated_frames_over_shared_edges_are_bit_identical() {
    // A tessellated floor seen from above: pixel rays through shared edges and vertices hit
    // two or more triangles at the same t, which the hit rule (t, then the lower id) resolves
    // whatever order the counting sort left in the cells. Every frame starts from garbage.
    let n = 24;
    let step = 4.0 / n as f32;
    let mut floor = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x0, z0) = (-2.0 + i as f32 * step, -2.0 + j as f32 * step);
            let a = Vec3::new(x0, 0.0, z0);
            let b = Vec3::new(x0 + step, 0.0, z0);
            let c = Vec3::new(x0, 0.0, z0 + step);
            let d = Vec3::new(x0 + step, 0.0, z0 + step);
            floor.extend([[a, c, b], [b, c, d]]);
        }
    }
    let set = set_of(&floor, true);
    let cam = camera(Vec3::new(0.0, 3.0, 0.01), Vec3::ZERO, 96, 96);
    let params = params(8, 4, SliceSpacing::Uniform);
    let first = check_scene("floor", &cam, &set, params, 1);
    let mut grid = grid_for(96, 96, params, 1);
    for run in 0..3 {
        gpu_frame(&mut grid, &cam, &set);
        let again = grid.read_trace(gpu()).unwrap();
        assert!(
            again
                .hits
                .iter()
                .map(hit_bits)
                .eq(first.hits.iter().map(hit_bits)),
            "floor, run {run}: hits differ"
        );
        assert_eq!(
            again.triangles_tested, first.triangles_tested,
            "floor, run {run}"
        );
    }
}

#[test]
fn empty_view_and_empty_set() {
    let set = random_soup(5, 200, 0.2);
    let away = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::new(0.0, 0.0, 10.0), 32, 32);
    let got = check_scene("looking away", &away, &set, uniform_params(), 1);
    assert!(got.hits.iter().all(|h| *h == RayHit::MISS));
    let empty = TriangleSet::new(&[], &[]).unwrap();
    let cam = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 32, 32);
    let got = check_scene("empty set", &cam, &empty, uniform_params(), 2);
    assert!(got.hits.iter().all(|h| *h == RayHit::MISS));
    assert!(got.triangles_tested.iter().all(|&n| n == 0));
}

#[test]
fn one_tile_holding_thousands_of_triangles() {
    // 3000 small triangles stacked in depth in front of one 8x8 tile (about 4 pixels off the
    // screen centre, which is a tile corner).
    let mut r = rng(9);
    let triangles: Vec<[Vec3; 3]> = (0..3000)
        .map(|_| {
            let c = Vec3::new(
                0.25 + r.random_range(-0.02..0.02),
                0.25 + r.random_range(-0.02..0.02),
                r.random_range(-2.0..0.0),
            );
            [
                c + Vec3::new(-0.01, -0.01, 0.0),
                c + Vec3::new(0.01, -0.01, 0.0),
                c + Vec3::new(0.0, 0.012, 0.0),
            ]
        })
        .collect();
    let set = set_of(&triangles, true);
    let cam = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 64, 64);
    let one_slice = params(8, 1, SliceSpacing::Uniform);
    let cpu = CameraGrid::build(cam, &set, one_slice).unwrap();
    assert!(cpu.stats().largest_cell > 2000, "{:?}", cpu.stats());
    for (grid_params, tiles_per_group) in [(one_slice, 1), (one_slice, 2), (uniform_params(), 2)] {
        let got = check_scene("crowded tile", &cam, &set, grid_params, tiles_per_group);
        assert_matches_bvh("crowded tile", &got, &cam, &set);
    }
}

#[test]
fn triangles_of_many_chunks_beside_a_crowded_tile() {
    // 2-pixel tiles: 128 x 80 tiles, so the big triangles cover thousands of tiles, dozens of
    // chunks each (`chunk_tiles`: 64 tiles here), which the build lists for invocations of
    // their own; the soup adds triangles of one chunk or a few. With the specks, 4200 within a
    // fifth of a pixel of pixel (170, 50), one tile holds more than a trace run, so that frame
    // also takes the stable path, whose emission reads the spans the chunked count wrote.
    // Small capacities: the first frames overflow (the chunk list with the pairs) and are
    // redone.
    let cam = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 256, 160);
    let mut triangles = vec![
        [
            Vec3::new(-40.0, -40.0, -1.0),
            Vec3::new(40.0, -40.0, -1.5),
            Vec3::new(0.0, 60.0, -1.2),
        ],
        [
            Vec3::new(-1.5, -1.0, 0.0),
            Vec3::new(1.5, -0.8, -0.4),
            Vec3::new(0.2, 1.1, 0.3),
        ],
    ];
    triangles.extend_from_slice(random_soup(77, 300, 0.4).vertices());
    let chunked_only = triangles.len();
    let mut r = rng(78);
    triangles.extend((0..4200).map(|_| {
        let t = r.random_range(1.5..2.5);
        let at = |x: u32| cam.eye() + cam.pixel_ray(x, 50) * t;
        let pixel = (at(171) - at(170)).length();
        let c =
            at(170) + Vec3::new(r.random_range(-0.1..0.1), r.random_range(-0.1..0.1), 0.0) * pixel;
        let s = 0.1 * pixel;
        [
            c + Vec3::new(-s, -s, 0.0),
            c + Vec3::new(s, -s, 0.0),
            c + Vec3::new(0.0, s, 0.0),
        ]
    }));
    for (what, count, spacing, crowded) in [
        ("chunks", chunked_only, SliceSpacing::Adaptive, false),
        (
            "chunks, crowded tile",
            triangles.len(),
            SliceSpacing::Adaptive,
            true,
        ),
        (
            "chunks, crowded tile, uniform",
            triangles.len(),
            SliceSpacing::Uniform,
            true,
        ),
    ] {
        let set = set_of(&triangles[..count], true);
        let grid_params = params(2, 8, spacing);
        let cpu = CameraGrid::build(cam, &set, grid_params).unwrap();
        assert!(
            cpu.spans()[0].unwrap().tile_count() > 64 * 64,
            "{what}: the big triangle spans many chunks"
        );
        let dims = cpu.dims();
        let longest_tile = (0..dims.tiles_x() * dims.tiles_y())
            .map(|tile| {
                let ranges = cpu.cell_ranges();
                let slices = dims.slices() as usize;
                let first = tile as usize * slices;
                ranges[first + slices - 1].end - ranges[first].start
            })
            .max()
            .unwrap();
        assert_eq!(
            longest_tile > WORK_ITEM_PAIRS,
            crowded,
            "{what}: {longest_tile} pairs"
        );
        let got = check_scene(what, &cam, &set, grid_params, 1);
        assert_matches_bvh(what, &got, &cam, &set);
    }
}

#[test]
fn direct_trace_pixel_groups_in_every_tile_shape() {
    // The direct trace's invocations trace four consecutive pixels of a tile each (the last of
    // a tile fewer when its pixels are not a multiple of four), which stop testing at their own
    // final slices. Specks stacked in depth within a pixel of pixel (22, 22), inside one tile
    // for every tile size below, make that tile longer than a trace run (work items) and stop
    // its pixels at different slices; a soup in front of a far wall fills the other tiles.
    // The image is no multiple of any tile size.
    let cam = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 61, 43);
    let mut triangles = random_soup(91, 500, 0.15).vertices().to_vec();
    triangles.extend([
        [
            Vec3::new(-9.0, -9.0, -2.0),
            Vec3::new(9.0, -9.0, -2.0),
            Vec3::new(9.0, 9.0, -2.0),
        ],
        [
            Vec3::new(-9.0, -9.0, -2.0),
            Vec3::new(9.0, 9.0, -2.0),
            Vec3::new(-9.0, 9.0, -2.0),
        ],
    ]);
    let mut r = rng(92);
    let at = |x: f32, y: f32, t: f32| {
        let dx = cam.pixel_ray(23, 22) - cam.pixel_ray(22, 22);
        let dy = cam.pixel_ray(22, 23) - cam.pixel_ray(22, 22);
        cam.eye() + (cam.pixel_ray(22, 22) + dx * x + dy * y) * t
    };
    triangles.extend((0..WORK_ITEM_PAIRS + 1000).map(|_| {
        let (x, y) = (r.random_range(-0.7..0.5), r.random_range(-0.7..0.5));
        let t = r.random_range(1.5..2.5);
        [at(x, y, t), at(x + 0.3, y, t), at(x, y + 0.3, t)]
    }));
    let set = set_of(&triangles, true);
    for (tile, k) in [(8, 1), (8, 2), (3, 1), (3, 3), (5, 2), (7, 2)] {
        let what = format!("{tile}x{tile} tiles, k={k}");
        let grid_params = params(tile, 8, SliceSpacing::Adaptive);
        let cpu = CameraGrid::build(cam, &set, grid_params).unwrap();
        let dims = cpu.dims();
        let slices = dims.slices() as usize;
        let crowded = (dims.tiles_x() * (22 / tile) + 22 / tile) as usize * slices;
        let ranges = cpu.cell_ranges();
        let crowded_pairs = ranges[crowded + slices - 1].end - ranges[crowded].start;
        assert!(
            crowded_pairs > WORK_ITEM_PAIRS,
            "{what}: {crowded_pairs} pairs"
        );
        let got = check_scene(&what, &cam, &set, grid_params, k);
        assert_matches_bvh(&what, &got, &cam, &set);
        // Some four pixels of one invocation stop after different numbers of tests.
        let tested = |p: u32| {
            let (x, y) = (16 + p % 8, 16 + p / 8);
            got.triangles_tested[(y * cam.width() + x) as usize]
        };
        if tile == 8 {
            assert!(
                (0..16).any(|i| (4 * i + 1..4 * i + 4).any(|p| tested(p) != tested(4 * i))),
                "{what}: the crowded tile's pixels all stop alike"
            );
        }
    }
}

#[test]
fn single_and_double_sided_culling() {
    // The same quad facing away from the camera, once single- and once double-sided.
    let quad = [
        [
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
        ],
        [
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
        ],
    ];
    let cam = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 32, 32);
    let single = check_scene(
        "back faces",
        &cam,
        &set_of(&quad, false),
        uniform_params(),
        1,
    );
    assert!(
        single.hits.iter().all(|h| !h.is_hit()),
        "single-sided back faces are culled"
    );
    let double = check_scene(
        "double-sided",
        &cam,
        &set_of(&quad, true),
        uniform_params(),
        2,
    );
    assert!(double.hits.iter().filter(|h| h.is_hit()).count() > 100);
    // Mixed: the random soups alternate sidedness.
    let mixed = random_soup(21, 400, 0.3);
    let got = check_scene("mixed sidedness", &cam, &mixed, uniform_params(), 2);
    assert_matches_bvh("mixed sidedness", &got, &cam, &mixed);
}

#[test]
fn tiles_per_group_tile_sizes_and_slice_counts_give_identical_hits() {
    let set = random_soup(31, 800, 0.2);
    let cam = camera(Vec3::new(0.6, -0.4, 3.2), Vec3::ZERO, 72, 56);
    let reference = check_scene("8x8, 16 slices, k=1", &cam, &set, uniform_params(), 1);
    let configs = [
        (8, 16, SliceSpacing::Uniform, 2),
        (4, 16, SliceSpacing::Uniform, 1),
        (4, 16, SliceSpacing::Uniform, 2),
        (4, 8, SliceSpacing::Uniform, 4),
        (16, 1, SliceSpacing::Uniform, 1),
        (8, 64, SliceSpacing::Uniform, 2),
        (8, 32, SliceSpacing::Geometric, 2),
        (2, 5, SliceSpacing::Geometric, 1),
    ];
    for (tile, slices, spacing, k) in configs {
        let what = format!("{tile}x{tile}, {slices} {spacing:?} slices, k={k}");
        let got = check_scene(&what, &cam, &set, params(tile, slices, spacing), k);
        // One adapter: the configuration may not change a single bit.
        let bits = |t: &TraceOutput| t.hits.iter().map(hit_bits).collect::<Vec<_>>();
        assert!(bits(&got) == bits(&reference), "{what}: hits differ");
        if (tile, slices, spacing) == (8, 16, SliceSpacing::Uniform) {
            assert_eq!(got.triangles_tested, reference.triangles_tested, "{what}");
        }
    }
}

#[test]
fn overflow_grows_and_the_redone_frame_is_the_same_image() {
    let set = random_soup(41, 3000, 0.1);
    let cam = camera(Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO, 64, 64);
    let gpu = gpu();
    // The defaults, with capacities far too small.
    let small = GpuGridConfig::new(64, 64, NEAR_CLIP, 100);
    let mut grid = GpuCameraGrid::new(gpu, small).unwrap();
    let redone = gpu_frame(&mut grid, &cam, &set);
    assert!(redone >= 1, "the frame overflowed and was redone");
    let grown = grid.config();
    assert!(
        grown.triangle_capacity >= 3000 && grown.pair_capacity > 100,
        "{grown:?}"
    );
    let after_growth = grid.read_trace(gpu).unwrap();
    let mut ample = GpuCameraGrid::new(
        gpu,
        GpuGridConfig {
            triangle_capacity: 4096,
            pair_capacity: 1 << 20,
            ..small
        },
    )
    .unwrap();
    assert_eq!(gpu_frame(&mut ample, &cam, &set), 0);
    let want = ample.read_trace(gpu).unwrap();
    // One adapter, the same inputs: bit-identical however the capacities came about.
    let bits = |t: &TraceOutput| t.hits.iter().map(hit_bits).collect::<Vec<_>>();
    assert!(
        bits(&after_growth) == bits(&want),
        "grown grid: hits differ"
    );
    assert_eq!(after_growth.triangles_tested, want.triangles_tested);
    // The same inputs again: bit-identical, with nothing to grow.
    assert_eq!(gpu_frame(&mut grid, &cam, &set), 0);
    let again = grid.read_trace(gpu).unwrap();
    assert!(bits(&again) == bits(&want), "second frame: hits differ");
    assert_eq!(again.triangles_tested, want.triangles_tested);
}

#[test]
fn an_overflowed_frame_reports_what_it_needed() {
    let set = random_soup(43, 500, 0.3);
    let cam = camera(Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO, 32, 32);
    let gpu = gpu();
    let mut grid = GpuCameraGrid::new(
        gpu,
        GpuGridConfig {
            width: 32,
            height: 32,
            params: uniform_params(),
            tiles_per_group: 1,
            triangle_capacity: 1000,
            pair_capacity: 10,
        },
    )
    .unwrap();
    let triangles = GpuTriangles::upload(gpu, &set).unwrap();
    grid.set_projection(gpu, &cam.into()).unwrap();
    run_pass(|pass| grid.record_frame(gpu, pass, triangles.inputs()).unwrap());
    let cpu = CameraGrid::build(cam, &set, uniform_params()).unwrap();
    let overflow = grid.read_overflow(gpu).unwrap();
    assert_eq!((overflow.pairs, overflow.triangles), (cpu.stats().pairs, 0));
    // Nothing was emitted, so nothing is traced: no silent truncation.
    assert_eq!(grid.read_stats(gpu).unwrap().pairs, 0);
    assert!(grid
        .read_trace(gpu)
        .unwrap()
        .hits
        .iter()
        .all(|h| !h.is_hit()));
    assert!(grid.grow_if_overflowed(gpu).unwrap());
    assert_eq!(grid.config().pair_capacity, cpu.stats().pairs.max(20));
}

#[test]
fn invalid_triangles_are_not_binned() {
    let mut triangles = gridrt::internals::reference::shapes::icosphere(Vec3::ZERO, 1.0, 1);
    triangles[3] = [Vec3::splat(f32::NAN); 3];
    triangles[7] = [Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
    let set = set_of(&triangles, false);
    let cam = camera(Vec3::new(0.2, 0.1, 3.0), Vec3::ZERO, 48, 48);
    let got = check_scene("invalid triangles", &cam, &set, uniform_params(), 2);
    assert!(got.hits.iter().all(|h| h.triangle != 3 && h.triangle != 7));
    assert_matches_bvh("invalid triangles", &got, &cam, &set);
}

#[test]
fn invalid_configurations_are_errors() {
    let gpu = gpu();
    let ok = GpuGridConfig {
        width: 32,
        height: 32,
        params: uniform_params(),
        tiles_per_group: 2,
        triangle_capacity: 10,
        pair_capacity: 10,
    };
    let bad = [
        GpuGridConfig {
            tiles_per_group: 0,
            ..ok
        },
        GpuGridConfig {
            tiles_per_group: 3,
            ..ok
        },
        GpuGridConfig { width: 0, ..ok },
        GpuGridConfig {
            params: params(0, 4, SliceSpacing::Uniform),
            ..ok
        },
        GpuGridConfig {
            params: params(8, 0, SliceSpacing::Uniform),
            ..ok
        },
        GpuGridConfig {
            params: GridParams {
                near_clip: f32::NAN,
                ..uniform_params()
            },
            ..ok
        },
    ];
    for config in bad {
        assert!(GpuCameraGrid::new(gpu, config).is_err(), "{config:?}");
    }
    let zero_tiles = GpuGridConfig {
        params: params(0, 4, SliceSpacing::Uniform),
        ..ok
    };
    assert!(matches!(
        GpuCameraGrid::new(gpu, zero_tiles),
        Err(GpuError::CameraGrid(CameraGridError::ZeroTileSize))
    ));
    // More tiles than the build's chunk loops are bounded for (`MAX_GRID_TILES`): refused
    // with the reason, before anything is allocated.
    let too_many_tiles = GpuGridConfig {
        width: 4096,
        height: 4096,
        params: params(1, 1, SliceSpacing::Uniform),
        ..ok
    };
    match GpuCameraGrid::new(gpu, too_many_tiles) {
        Err(GpuError::InvalidArgument(message)) => {
            assert!(message.contains("16777216 tiles"), "{message}")
        }
        Err(e) => panic!("another error: {e}"),
        Ok(_) => panic!("a grid of 16M tiles was made"),
    }
    let mut grid = GpuCameraGrid::new(gpu, ok).unwrap();
    let wrong_size = camera(Vec3::new(0.0, 0.0, 3.0), Vec3::ZERO, 16, 32);
    assert!(grid.set_projection(gpu, &wrong_size.into()).is_err());
}

#[test]
fn brute_force_kernels_match_the_bvh() {
    // 41x29 pixels: the direct kernel's last invocation has rays past the image. More
    // triangles than one dispatch's range: the later dispatches keep the earlier hits.
    let gpu = gpu();
    let set = random_soup(51, GpuBruteForce::RANGE as usize + 700, 0.05);
    let cam = camera(Vec3::new(0.2, 0.4, 3.0), Vec3::ZERO, 41, 29);
    let triangles = GpuTriangles::upload(gpu, &set).unwrap();
    let mut outputs = Vec::new();
    for variant in [TraceVariant::Staged, TraceVariant::Direct] {
        let tracer = GpuBruteForce::new(gpu, 41, 29, NEAR_CLIP, set.len() as u32, variant).unwrap();
        tracer.set_projection(gpu, &cam.into()).unwrap();
        fill_garbage(tracer.hits(), 5);
        run_pass(|pass| tracer.record(gpu, pass, triangles.inputs()).unwrap());
        let hits: Vec<RayHit> = gpu.read_buffer(tracer.hits(), 41 * 29).unwrap();
        let got = TraceOutput {
            hits,
            triangles_tested: Vec::new(),
        };
        let what = format!("brute force, {}", variant.name());
        assert_matches_bvh(&what, &got, &cam, &set);
        assert!(got.hits.iter().any(|h| h.is_hit()), "{what}: no hit");
        outputs.push(got.hits);
    }
    assert!(
        outputs[0] == outputs[1],
        "the staged and direct brute-force kernels give other hits"
    );
}

#[test]
fn one_grid_serves_changing_scenes_and_cameras() {
    // Frames alternate between two triangle sets and move the camera: bind groups made for
    // one set must not leak into frames of the other.
    let gpu = gpu();
    let sets = [
        random_soup(61, 400, 0.2),
        set_of(
            &gridrt::internals::reference::shapes::icosphere(Vec3::ZERO, 1.0, 2),
            false,
        ),
    ];
    let mut grid = grid_for(48, 48, uniform_params(), 2);
    for frame in 0..4u32 {
        let set = &sets[frame as usize % 2];
        let eye = Vec3::new(0.5 * frame as f32 - 1.0, 0.4, 3.0);
        let cam = camera(eye, Vec3::ZERO, 48, 48);
        gpu_frame(&mut grid, &cam, set);
        let cpu = CameraGrid::build(cam, set, uniform_params()).unwrap();
        let what = format!("frame {frame}");
        assert_same_trace(
            &what,
            &cam,
            set,
            &grid.read_trace(gpu).unwrap(),
            &cpu.trace(),
        );
    }
}

#[test]
fn a_trace_of_more_than_65535_workgroups_folds_into_2d() {
    // 261 x 257 tiles of 4x4 pixels, one per workgroup: 67077 workgroups, which fold into
    // 33539 x 2 = 67078, so one workgroup of the fold is spare and must do nothing.
    let set = set_of(
        &gridrt::internals::reference::shapes::icosphere(Vec3::ZERO, 1.0, 2),
        false,
    );
    let cam = camera(Vec3::new(0.3, 0.2, 2.5), Vec3::ZERO, 1044, 1028);
    let got = check_scene(
        "folded trace",
        &cam,
        &set,
        params(4, 2, SliceSpacing::Uniform),
        1,
    );
    assert!(
        got.hits[0..1044].iter().all(|h| !h.is_hit()),
        "top row misses"
    );
    assert!(got.hits[514 * 1044 + 522].is_hit(), "centre hits");
}

#[test]
fn spherical_light_grid_matches_the_cpu_model_within_trigonometry_rounding() {
    use gridrt::internals::camera_grid::SphericalProjection;
    let gpu = gpu();
    let set = random_soup(14, 1500, 0.2);
    // A light inside the soup sees it all around; one outside sees a small patch; a window
    // with a depth limit (as light grids fit) images part of the soup at finer angles: the
    // triangles whose nearest point lies within the limit (230 of the window's rays hit one).
    for (light, window, min_hits) in [
        (Vec3::new(0.05, -0.1, 0.02), None, 1000),
        (Vec3::new(2.5, 1.5, 0.5), None, 50),
        (
            Vec3::new(0.05, -0.1, 0.02),
            Some(((-0.8, 1.1), (-0.6, 0.4), 0.15)),
            150,
        ),
    ] {
        let mut projection =
            SphericalProjection::new(light, Vec3::Z, Vec3::X, -Vec3::Y, 64, 32).unwrap();
        if let Some((azimuth, elevation, depth_limit)) = window {
            projection = projection
                .with_window(azimuth, elevation, depth_limit)
                .unwrap();
        }
        for (spacing, k) in [(SliceSpacing::Geometric, 1), (SliceSpacing::Uniform, 2)] {
            let grid_params = params(8, 8, spacing);
            let mut grid = grid_for(64, 32, grid_params, k);
            let triangles = GpuTriangles::upload(gpu, &set).unwrap();
            grid.set_projection(gpu, &projection.into()).unwrap();
            loop {
                fill_garbage(grid.hits(), 3);
                run_pass(|pass| grid.record_frame(gpu, pass, triangles.inputs()).unwrap());
                if !grid.grow_if_overflowed(gpu).unwrap() {
                    break;
                }
            }
            let got = grid.read_trace(gpu).unwrap().hits;
            let want = CameraGrid::build(projection, &set, grid_params)
                .unwrap()
                .trace()
                .hits;
            // WGSL's sin and cos may round differently from Rust's, so ray directions can
            // differ in the last bits, which the tolerances of `common::hits` cover.
            let rays = |i| pixel_test_ray(&projection, NEAR_CLIP, i);
            for (i, (g, w)) in got.iter().zip(&want).enumerate() {
                if let Err(e) = common::hits::check_hit(&set, &rays(i), g, w) {
                    panic!("{light} {spacing:?}: ray {i}: {e}");
                }
            }
            let hits = got.iter().filter(|h| h.is_hit()).count();
            assert!(hits > min_hits, "{light}: {hits} hits");
        }
    }
}

#[test]
fn binning_and_tracing_for_one_projection_kind_give_what_any_kind_gives() {
    use gridrt::internals::camera_grid::{ProjectionKind, SphericalProjection};
    let gpu = gpu();
    let set = random_soup(15, 1500, 0.2);
    let triangles = GpuTriangles::upload(gpu, &set).unwrap();
    let mut grid = grid_for(64, 32, params(8, 8, SliceSpacing::Adaptive), 1);
    let frame = |grid: &mut GpuCameraGrid| {
        loop {
            fill_garbage(grid.hits(), 4);
            fill_garbage(grid.counters(), 5);
            run_pass(|pass| grid.record_frame(gpu, pass, triangles.inputs()).unwrap());
            if !grid.grow_if_overflowed(gpu).unwrap() {
                break;
            }
        }
        let hits: Vec<[u32; 4]> = grid
            .read_trace(gpu)
            .unwrap()
            .hits
            .iter()
            .map(hit_bits)
            .collect();
        (grid.read_stats(gpu).unwrap(), hits)
    };
    let pinhole = camera(Vec3::new(0.3, 0.5, 3.5), Vec3::ZERO, 64, 32);
    let spherical = SphericalProjection::new(
        Vec3::new(0.05, -0.1, 0.02),
        Vec3::Z,
        Vec3::X,
        -Vec3::Y,
        64,
        32,
    )
    .unwrap();
    for (projection, kind) in [
        (GpuProjection::from(pinhole), ProjectionKind::Pinhole),
        (spherical.into(), ProjectionKind::Spherical),
    ] {
        grid.set_projection(gpu, &projection).unwrap();
        assert_eq!(grid.projection_kind(), Some(kind));
        let (stats, hits) = frame(&mut grid);
        assert!(stats.binned_triangles > 1000, "{kind:?}: {stats:?}");
        grid.set_projection_kind(None);
        let (any_stats, any_hits) = frame(&mut grid);
        assert_eq!(stats, any_stats, "{kind:?}: counters");
        assert!(hits == any_hits, "{kind:?}: hits differ");
        let other = match kind {
            ProjectionKind::Pinhole => ProjectionKind::Spherical,
            ProjectionKind::Spherical => ProjectionKind::Pinhole,
        };
        // Binning and tracing for the other kind bin nothing of this camera, and its rays
        // (set up as the other kind's) meet an empty grid.
        grid.set_projection_kind(Some(other));
        let (other_stats, other_hits) = frame(&mut grid);
        assert_eq!(other_stats.binned_triangles, 0, "{kind:?}");
        assert!(
            other_hits.iter().all(|h| *h == hit_bits(&RayHit::MISS)),
            "{kind:?}"
        );
    }
}

#[test]
fn binning_and_tracing_compiled_for_one_sidedness_give_what_per_triangle_flags_give() {
    use gridrt::internals::camera_grid::Sidedness;
    let gpu = gpu();
    let soup = random_soup(16, 1500, 0.2);
    let corners = soup.vertices().to_vec();
    let cam = camera(Vec3::new(0.3, 0.5, 3.5), Vec3::ZERO, 64, 32);
    // Hits and tests per pixel of a frame, and the build's counters.
    let frame = |grid: &mut GpuCameraGrid, set: &TriangleSet| {
        gpu_frame(grid, &cam, set);
        let trace = grid.read_trace(gpu).unwrap();
        let hits: Vec<[u32; 4]> = trace.hits.iter().map(hit_bits).collect();
        (grid.read_stats(gpu).unwrap(), hits, trace.triangles_tested)
    };
    for (double_sided, sidedness, other) in [
        (true, Sidedness::DoubleSided, Sidedness::SingleSided),
        (false, Sidedness::SingleSided, Sidedness::DoubleSided),
    ] {
        let set = TriangleSet::new(&corners, &vec![double_sided; corners.len()]).unwrap();
        assert_eq!(Sidedness::of(set.double_sided().iter().copied()), sidedness);
        for variant in [TraceVariant::Direct, TraceVariant::Staged] {
            let what = format!("{sidedness:?}, {}", variant.name());
            let mut grid = grid_for(64, 32, params(8, 8, SliceSpacing::Adaptive), 1);
            grid.set_trace_variant(gpu, variant).unwrap();
            assert_eq!(grid.sidedness(), Sidedness::Mixed);
            let mixed = frame(&mut grid, &set);
            assert!(mixed.0.binned_triangles > 500, "{what}: {:?}", mixed.0);
            grid.set_sidedness(sidedness);
            let alike = frame(&mut grid, &set);
            assert_eq!(alike.0, mixed.0, "{what}: counters");
            assert!(alike.1 == mixed.1, "{what}: hits differ");
            assert_eq!(alike.2, mixed.2, "{what}: tests per pixel");
            // The compiled case, not the flags, decides: compiled for the other kind, the
            // same triangles bin and hit otherwise (back faces are seen in this soup).
            grid.set_sidedness(other);
            let wrong = frame(&mut grid, &set);
            assert!(
                wrong.1 != mixed.1,
                "{what}: compiled for {other:?}, same hits"
            );
        }
    }
    // A scene of both kinds, and one of none, stays `Mixed`.
    assert_eq!(
        Sidedness::of(soup.double_sided().iter().copied()),
        Sidedness::Mixed
    );
    assert_eq!(Sidedness::of([]), Sidedness::Mixed);
}

/// A corridor seen from inside: floor, ceiling and walls of `segments` unit squares (two
/// triangles each) along -z from the eye, with a few pillars, so most triangles crowd far
/// away and near ones cover many tiles: the view adaptive slices are for.
fn corridor(segments: u32) -> Vec<[Vec3; 3]> {
    let mut triangles = Vec::new();
    let mut quad = |a: Vec3, b: Vec3, c: Vec3, d: Vec3| {
        triangles.push([a, b, c]);
        triangles.push([a, c, d]);
    };
    for i in 0..segments {
        let (z0, z1) = (-(i as f32), -(i as f32) - 1.0);
        for (x0, y0, x1, y1) in [
            (-1.0, -1.0, 1.0, -1.0),
            (1.0, 1.0, -1.0, 1.0),
            (-1.0, 1.0, -1.0, -1.0),
            (1.0, -1.0, 1.0, 1.0),
        ] {
            quad(
                Vec3::new(x0, y0, z0),
                Vec3::new(x1, y1, z0),
                Vec3::new(x1, y1, z1),
                Vec3::new(x0, y0, z1),
            );
        }
        if i % 5 == 3 {
            let x = if i % 2 == 0 { -0.5 } else { 0.4 };
            quad(
                Vec3::new(x - 0.1, -1.0, z0),
                Vec3::new(x + 0.1, -1.0, z0),
                Vec3::new(x + 0.1, 1.0, z0),
                Vec3::new(x - 0.1, 1.0, z0),
            );
        }
    }
    triangles
}

#[test]
fn adaptive_slices_match_the_cpu_model_and_the_bvh() {
    let adaptive = |tile, slices| params(tile, slices, SliceSpacing::Adaptive);
    let hall = set_of(&corridor(40), true);
    let inside = camera(
        Vec3::new(0.1, 0.05, -0.2),
        Vec3::new(0.0, 0.0, -40.0),
        64,
        48,
    );
    let soup = random_soup(5, 1500, 0.1);
    let outside = camera(Vec3::new(0.3, 0.5, 3.5), Vec3::ZERO, 72, 40);
    for (what, cam, set) in [("corridor", &inside, &hall), ("soup", &outside, &soup)] {
        for (tile, slices, k) in [(8, 8, 1), (8, 32, 1), (4, 5, 2), (8, 1, 1), (2, 64, 1)] {
            let what = format!("{what}, {tile}x{tile}, {slices} adaptive slices, k={k}");
            let got = check_scene(&what, cam, set, adaptive(tile, slices), k);
            assert_matches_bvh(&what, &got, cam, set);
            assert!(
                got.hits.iter().filter(|h| h.is_hit()).count() > 100,
                "{what}: scene is seen"
            );
        }
    }
    // Bit-identical run to run.
    let mut grid = grid_for(64, 48, adaptive(8, 8), 1);
    gpu_frame(&mut grid, &inside, &hall);
    let first = grid.read_trace(gpu()).unwrap();
    gpu_frame(&mut grid, &inside, &hall);
    let second = grid.read_trace(gpu()).unwrap();
    assert!(
        first
            .hits
            .iter()
            .map(hit_bits)
            .eq(second.hits.iter().map(hit_bits)),
        "two runs: the same bits"
    );
    assert_eq!(first.triangles_tested, second.triangles_tested);
}

#[test]
fn adaptive_slices_edge_cases() {
    let adaptive = params(8, 8, SliceSpacing::Adaptive);
    let eye = Vec3::new(0.0, 0.0, 2.0);
    let cam = camera(eye, Vec3::ZERO, 40, 32);
    let quad = |z: f32, x: f32| {
        [
            [
                Vec3::new(x - 0.3, -0.3, z),
                Vec3::new(x + 0.3, -0.3, z),
                Vec3::new(x + 0.3, 0.3, z),
            ],
            [
                Vec3::new(x - 0.3, -0.3, z),
                Vec3::new(x + 0.3, 0.3, z),
                Vec3::new(x - 0.3, 0.3, z),
            ],
        ]
    };
    let one = vec![quad(0.0, 0.0)[0]];
    let same_depth: Vec<[Vec3; 3]> = (0..6)
        .flat_map(|i| quad(0.0, i as f32 * 0.4 - 1.0))
        .collect();
    // Behind the eye: nothing is binned.
    let behind: Vec<[Vec3; 3]> = quad(3.0, 0.0).to_vec();
    // Reaching through the near plane (near = the near clip) with one far speck.
    let mut through = vec![[
        Vec3::new(-5.0, -0.5, 2.5),
        Vec3::new(5.0, -0.5, 2.5),
        Vec3::new(0.0, -0.5, -20.0),
    ]];
    through.extend(quad(-30.0, 0.0));
    let cases: [(&str, Vec<[Vec3; 3]>); 5] = [
        ("no triangles", Vec::new()),
        ("one triangle", one),
        ("all at one depth", same_depth),
        ("all behind the eye", behind),
        ("through the near plane", through),
    ];
    for (what, triangles) in cases {
        let set = set_of(&triangles, true);
        let got = check_scene(what, &cam, &set, adaptive, 1);
        assert_matches_bvh(what, &got, &cam, &set);
        let cpu = CameraGrid::build(cam, &set, adaptive).unwrap();
        match cpu.slice_layout() {
            None => assert!(got.hits.iter().all(|h| !h.is_hit()), "{what}: nothing seen"),
            Some(layout) => {
                let b = layout.boundaries();
                assert_eq!(b.len(), 9, "{what}");
                assert!(b.windows(2).all(|w| w[0] <= w[1]), "{what}: {b:?}");
                assert_eq!((b[0], b[8]), (layout.near(), layout.far()), "{what}");
            }
        }
    }
}
