//! The camera-grid tracer's loop bound (issue 10, part 3): lavapipe ends every loop of an
//! invocation silently after 65535 iterations in all, so a tile whose rays must test more
//! triangles than that is traced in work items of [`WORK_ITEM_PAIRS`] pairs per tile, and the
//! trip count of one invocation is bounded by [`trace_loop_bound`] for any scene.
//!
//! GPU hits are compared with the BVH under the rule of `common::hits` (same triangle within
//! ulp bounds, or a tie verified in f64); on lavapipe's Vulkan driver, where the GPU grid is
//! bit-identical to the CPU model, bits and per-pixel test counts are compared too.

mod common;

use common::hits::{assert_hits_agree, bit_exact_adapter, TestRay};
use common::*;
use glam::Vec3;
use gridrt::internals::camera_grid::gpu::{trace_loop_bound, LOOP_ITERATION_LIMIT};
use gridrt::internals::camera_grid::{
    CameraGrid, CellOrder, GpuCameraGrid, GpuGridConfig, GpuTriangles, GridParams,
    PinholeProjection, Projection, SliceSpacing, TraceOutput, TraceVariant, WORK_ITEM_PAIRS,
};
use gridrt::internals::reference::{Bvh, CullMode, RayHit, TriangleSet};
use gridrt::GpuError;
use rand::Rng;

const NEAR_CLIP: f32 = 1e-3;
fn params(tile_size: u32, slice_count: u32) -> GridParams {
    GridParams {
        tile_size,
        slice_count,
        spacing: SliceSpacing::Uniform,
        near_clip: NEAR_CLIP,
    }
}

fn camera(width: u32, height: u32) -> PinholeProjection {
    PinholeProjection::look_at(
        Vec3::new(0.0, 0.0, 5.0),
        Vec3::ZERO,
        Vec3::Y,
        60f32.to_radians(),
        width,
        height,
    )
    .unwrap()
}

/// The world point seen at screen position (`sx`, `sy`) (pixels, y down) at `depth`.
fn on_screen(camera: &PinholeProjection, sx: f32, sy: f32, depth: f32) -> Vec3 {
    let (w, h) = (camera.width() as f32, camera.height() as f32);
    let tan = camera.tan_half_fov_y();
    let x = (2.0 * sx / w - 1.0) * tan * w / h;
    let y = (1.0 - 2.0 * sy / h) * tan;
    camera.eye() + depth * (camera.right() * x + camera.up() * y + camera.forward())
}

/// A small triangle around screen point (`sx`, `sy`), `radius` pixels, at `depth`.
fn speck(camera: &PinholeProjection, sx: f32, sy: f32, radius: f32, depth: f32) -> [Vec3; 3] {
    [
        on_screen(camera, sx - radius, sy + radius, depth),
        on_screen(camera, sx + radius, sy + radius, depth),
        on_screen(camera, sx, sy - radius, depth),
    ]
}

/// `specks` tiny triangles at random depths around the pixel corners inside tile (1, 1) of
/// 8x8 tiles (so that no pixel ray hits them, and every ray of the tile must test them all),
/// a few hundred covering four pixel centres, and a screen-filling quad behind them.
fn dense_tile(camera: &PinholeProjection, specks: usize) -> TriangleSet {
    let mut r = rng(10);
    let mut triangles = Vec::with_capacity(specks + 400);
    for i in 0..specks {
        let corner = (i % 49) as u32;
        let (sx, sy) = ((9 + corner % 7) as f32, (9 + corner / 7) as f32);
        let depth = r.random_range(4.0..6.0);
        triangles.push(speck(camera, sx, sy, 0.15, depth));
    }
    for i in 0..400 {
        let (sx, sy) = [(10.5, 10.5), (12.5, 9.5), (13.5, 14.5), (9.5, 13.5)][i % 4];
        let depth = r.random_range(4.0..6.0);
        triangles.push(speck(camera, sx, sy, 0.35, depth));
    }
    let (w, h) = (camera.width() as f32, camera.height() as f32);
    let far = 8.0;
    let [a, b, c, d] = [
        (-1.0, -1.0),
        (w + 1.0, -1.0),
        (-1.0, h + 1.0),
        (w + 1.0, h + 1.0),
    ]
    .map(|(x, y)| on_screen(camera, x, y, far));
    triangles.push([a, c, b]);
    triangles.push([b, c, d]);
    TriangleSet::new(&triangles, &vec![true; triangles.len()]).unwrap()
}

/// One GPU frame (garbage in the outputs first), grown and redone until it fits.
fn gpu_trace(
    camera: &PinholeProjection,
    set: &TriangleSet,
    params: GridParams,
    k: u32,
    variant: TraceVariant,
) -> TraceOutput {
    let gpu = gpu();
    let mut grid = GpuCameraGrid::new(
        gpu,
        GpuGridConfig {
            width: camera.width(),
            height: camera.height(),
            params,
            tiles_per_group: k,
            triangle_capacity: set.len() as u32,
            pair_capacity: 4 * set.len() as u32,
        },
    )
    .unwrap();
    grid.set_trace_variant(gpu, variant).unwrap();
    let triangles = GpuTriangles::upload(gpu, set).unwrap();
    grid.set_projection(gpu, &(*camera).into()).unwrap();
    for seed in 0.. {
        for (i, buffer) in [grid.hits(), grid.triangles_tested()]
            .into_iter()
            .enumerate()
        {
            let words = random_u32(seed * 2 + i as u64, (buffer.size() / 4) as usize, 0);
            gpu.queue
                .write_buffer(buffer, 0, bytemuck::cast_slice(&words));
        }
        run_pass(|pass| grid.record_frame(gpu, pass, triangles.inputs()).unwrap());
        if !grid.grow_if_overflowed(gpu).unwrap() {
            break;
        }
    }
    grid.read_trace(gpu).unwrap()
}

/// Per pixel (row-major) the ray the grid traces.
fn pixel_rays(cam: &PinholeProjection) -> Vec<TestRay> {
    let mut rays = Vec::new();
    for y in 0..cam.height() {
        for x in 0..cam.width() {
            let dir = cam.pixel_ray(x, y);
            rays.push(TestRay {
                origin: cam.eye(),
                dir,
                t_min: NEAR_CLIP / cam.depth_per_unit_t(dir),
                t_max: f32::INFINITY,
                cull: CullMode::SingleSidedBackFaces,
            });
        }
    }
    rays
}

/// The GPU trace against the BVH and, on a bit-exact adapter, the CPU model's test counts;
/// the CPU model against the BVH (bit for bit).
fn check_against_references(
    what: &str,
    cam: &PinholeProjection,
    set: &TriangleSet,
    got: &TraceOutput,
    want: &TraceOutput,
) {
    let bvh = Bvh::build(set);
    let rays = pixel_rays(cam);
    let reference: Vec<RayHit> = rays
        .iter()
        .map(|r| bvh.closest_hit(r.origin, r.dir, r.t_min, r.t_max, r.cull))
        .collect();
    assert!(
        want.hits == reference,
        "{what}: CPU model differs from the BVH"
    );
    assert_hits_agree(what, set, |i| rays[i], &got.hits, &reference);
    if bit_exact_adapter() {
        assert_eq!(
            got.triangles_tested, want.triangles_tested,
            "{what}: tests per pixel"
        );
    }
}

#[test]
fn a_dense_model_in_one_tile_matches_the_bvh_in_every_pixel() {
    let cam = camera(16, 16);
    let set = dense_tile(&cam, 200_000);
    let params = params(8, 8);
    let cpu = CameraGrid::build(cam, &set, params).unwrap();
    let want = cpu.trace();
    // Without work items one invocation of that tile would test this many triangles.
    let most_tests = *want.triangles_tested.iter().max().unwrap();
    assert!(
        u64::from(most_tests) > 2 * LOOP_ITERATION_LIMIT,
        "the scene must defeat lavapipe's loop cap: {most_tests} tests"
    );
    for (k, variant) in [(1, TraceVariant::Direct), (2, TraceVariant::Staged)] {
        let got = gpu_trace(&cam, &set, params, k, variant);
        let what = format!("dense tile, k = {k}, {}", variant.name());
        check_against_references(&what, &cam, &set, &got, &want);
        assert!(
            got.hits.iter().all(|h| h.is_hit()),
            "{what}: the back quad fills the screen"
        );
        // The four covered pixels hit a speck, the others the quad behind.
        let specks_hit = got
            .hits
            .iter()
            .filter(|h| h.triangle < set.len() as u32 - 2)
            .count();
        assert_eq!(specks_hit, 4, "{what}");
        // Same frame, same bits (the resolve is order-independent).
        let again = gpu_trace(&cam, &set, params, k, variant);
        assert!(
            again.hits == got.hits && again.triangles_tested == got.triangles_tested,
            "{what}: not deterministic"
        );
    }
}

#[test]
fn runs_of_a_crowded_tile_keep_the_hit_of_the_nearest_run_and_count_every_run() {
    // 3 runs' worth of specks, and pixels whose hit lies in the first, middle and last run:
    // covered pixels' specks are spread over all depths, so their hits land in any run.
    let cam = camera(16, 16);
    let set = dense_tile(&cam, 3 * WORK_ITEM_PAIRS as usize);
    for (slices, k) in [(1, 1), (8, 2), (3, 1)] {
        let params = params(8, slices);
        let cpu = CameraGrid::build(cam, &set, params).unwrap();
        let want = cpu.trace();
        for variant in [TraceVariant::Staged, TraceVariant::Direct] {
            let got = gpu_trace(&cam, &set, params, k, variant);
            check_against_references(
                &format!("{slices} slices, k = {k}, {}", variant.name()),
                &cam,
                &set,
                &got,
                &want,
            );
        }
        // With one slice the early exit cannot act: the tile's rays test every pair of every run.
        if slices == 1 {
            let tile_pairs = cpu.cell_ranges()[cpu.dims().cell_key(1, 1, 0) as usize];
            let all = tile_pairs.end - tile_pairs.start;
            assert!(all > 2 * WORK_ITEM_PAIRS);
            assert_eq!(want.triangles_tested[9 * 16 + 9], all);
        }
    }
}

#[test]
fn a_crowded_tile_sorts_its_cells_stably_unless_no_consumer_depends_on_the_order() {
    // Tile (1, 1) holds more than one run of pairs, so by default the frame's pairs are
    // sorted stably: the GPU's pair list is the CPU model's, order within cells included.
    // The grid records the sort only once a frame needed it: the first such frame flags
    // itself for a redo, and later frames sort without one. Under `CellOrder::Any` the
    // counting sort's scatter places them: the same triangles in every cell, and the same
    // hits.
    let cam = camera(16, 16);
    // Many workgroups of pairs, so that lavapipe's threads interleave their atomic adds.
    let set = dense_tile(&cam, 50_000);
    let params = params(8, 2);
    let cpu = CameraGrid::build(cam, &set, params).unwrap();
    let want: Vec<(u32, u32)> = cpu.pairs().iter().map(|p| (p.key, p.triangle)).collect();
    let gpu = gpu();
    let triangles = GpuTriangles::upload(gpu, &set).unwrap();
    let mut grid = GpuCameraGrid::new(
        gpu,
        GpuGridConfig {
            width: 16,
            height: 16,
            params,
            tiles_per_group: 1,
            triangle_capacity: set.len() as u32,
            pair_capacity: want.len() as u32,
        },
    )
    .unwrap();
    grid.set_projection(gpu, &cam.into()).unwrap();
    assert_eq!(grid.cell_order(), CellOrder::StableInCrowdedTiles);
    for order in [CellOrder::StableInCrowdedTiles, CellOrder::Any] {
        grid.set_cell_order(gpu, order);
        // Garbage first: a grid of any cell order lists no tiles, and must still trace
        // every pixel.
        fill_garbage(grid.hits(), 9);
        run_pass(|pass| grid.record_frame(gpu, pass, triangles.inputs()).unwrap());
        if order == CellOrder::StableInCrowdedTiles {
            let overflow = grid.read_overflow(gpu).unwrap();
            assert!(
                overflow.unsorted,
                "the first crowded frame asks for the sort"
            );
            assert!(grid.grow_if_overflowed(gpu).unwrap());
            for _ in 0..2 {
                run_pass(|pass| grid.record_frame(gpu, pass, triangles.inputs()).unwrap());
                assert!(!grid.grow_if_overflowed(gpu).unwrap());
            }
        }
        assert!(!grid.grow_if_overflowed(gpu).unwrap());
        let got = read_cell_pairs(
            &grid,
            cpu.cell_ranges().len(),
            want.len(),
            order == CellOrder::Any,
        );
        assert!(got == want, "{order:?}: pairs differ from the CPU model's");
        let traced = grid.read_trace(gpu).unwrap();
        let rays = pixel_rays(&cam);
        assert_hits_agree(
            &format!("{order:?}"),
            &set,
            |i| rays[i],
            &traced.hits,
            &cpu.trace().hits,
        );
    }
}

/// Loop iterations of one `trace_work_items` invocation in a workgroup whose rays never
/// become final (the worst case: the workgroup walks every slice), following the shader's
/// loops (each counts its iterations plus its exit test): `cells[slice][tile]` pairs per cell
/// of the workgroup's tiles, work item `part`, the invocation's tile `my_tile`.
fn simulated_trips(
    cells: &[Vec<u32>],
    part: u32,
    my_tile: usize,
    invocations: u32,
    group_count: u32,
) -> u64 {
    let batch = 64u32;
    let run_begin = part * WORK_ITEM_PAIRS;
    let run_end = run_begin + WORK_ITEM_PAIRS;
    let tiles = cells[0].len();
    let mut trips = u64::from(u32::BITS - group_count.leading_zeros()) + 1;
    let mut position = vec![0u32; tiles];
    trips += 1; // the slice loop's exit
    for row in cells {
        trips += 1 + tiles as u64 + 1; // a slice, and the any-triangles scan
        if row.iter().all(|&n| n == 0) {
            continue;
        }
        trips += tiles as u64 + 1; // the slice table
        let mut clipped = vec![0u32; tiles];
        for i in 0..tiles {
            let first = position[i].max(run_begin);
            let end = (position[i] + row[i]).min(run_end);
            clipped[i] = end.saturating_sub(first);
            position[i] += row[i];
        }
        let total: u32 = clipped.iter().sum();
        let my_first: u32 = clipped[..my_tile].iter().sum();
        let my_end = my_first + clipped[my_tile];
        let mut batch_start = 0;
        while batch_start < total {
            trips += 1;
            for j in (0..batch).step_by(invocations as usize) {
                trips += 1;
                if batch_start + j < total {
                    // The tile search: the tile holding the position, plus the exit.
                    let mut tile = 0;
                    let mut end = clipped[0];
                    while batch_start + j >= end {
                        tile += 1;
                        end += clipped[tile];
                        trips += 1;
                    }
                    trips += 1;
                }
            }
            trips += 1;
            let tests = my_end
                .min(batch_start + batch)
                .saturating_sub(my_first.max(batch_start));
            trips += u64::from(tests) + 1;
            batch_start += batch;
        }
        trips += 1;
    }
    trips
}

#[test]
fn the_trip_bound_holds_for_adversarial_cells_and_stays_under_the_cap() {
    let mut r = rng(3);
    for (tile_size, k, slices) in [
        (8, 1, 8),
        (8, 2, 16),
        (4, 4, 8),
        (2, 4, 8),
        (1, 1, 64),
        (4, 2, 200),
    ] {
        let bound = trace_loop_bound(tile_size, k, slices);
        assert!(
            bound <= LOOP_ITERATION_LIMIT,
            "{tile_size}/{k}/{slices}: {bound}"
        );
        let tiles = (k * k) as usize;
        let invocations = (k * tile_size).pow(2);
        let c = WORK_ITEM_PAIRS;
        // Everything in one cell; one slice each just over a batch; runs cut mid-cell; all
        // tiles full; random.
        let layouts: Vec<Vec<Vec<u32>>> = vec![
            (0..slices)
                .map(|s| vec![if s == 0 { 20 * c } else { 0 }; tiles])
                .collect(),
            (0..slices).map(|_| vec![65; tiles]).collect(),
            (0..slices).map(|s| vec![c / 3 + s; tiles]).collect(),
            (0..slices).map(|_| vec![c; tiles]).collect(),
            (0..slices)
                .map(|_| {
                    (0..tiles)
                        .map(|_| r.random_range(0..3 * c / slices.min(8) + 2))
                        .collect()
                })
                .collect(),
        ];
        for cells in &layouts {
            let longest = (0..tiles)
                .map(|i| cells.iter().map(|row| row[i]).sum::<u32>())
                .max()
                .unwrap();
            for part in 0..longest.div_ceil(c).max(1) {
                for my_tile in 0..tiles {
                    let trips = simulated_trips(cells, part, my_tile, invocations, 1 << 20);
                    assert!(
                        trips <= bound,
                        "{tile_size}/{k}/{slices}, part {part}, tile {my_tile}: {trips} > {bound}"
                    );
                }
            }
        }
        // Without the runs, an invocation of the one-cell layout would loop over all its pairs.
        assert!(u64::from(20 * c) > LOOP_ITERATION_LIMIT);
    }
}

#[test]
fn configurations_whose_bound_exceeds_the_cap_are_refused() {
    // Every tile size and group side the tracer accepts, at its default 8 slices and at 64.
    for slices in [8, 64] {
        for k in 1..=4u32 {
            for tile_size in (1..=16u32).filter(|t| (k * t).pow(2) <= 256) {
                let bound = trace_loop_bound(tile_size, k, slices);
                let allowed = bound <= LOOP_ITERATION_LIMIT;
                // The only refused ones: 16-pixel workgroups of 16 tiles (each staging loop
                // step searches 16 tiles).
                assert_eq!(
                    allowed,
                    !(k == 4 && tile_size == 1),
                    "{tile_size}/{k}/{slices}: {bound}"
                );
            }
        }
    }
    let config = |tile_size, k, slices| GpuGridConfig {
        width: 64,
        height: 64,
        params: params(tile_size, slices),
        tiles_per_group: k,
        triangle_capacity: 16,
        pair_capacity: 64,
    };
    assert!(matches!(
        GpuCameraGrid::new(gpu(), config(1, 4, 8)),
        Err(GpuError::InvalidArgument(_))
    ));
    assert!(matches!(
        GpuCameraGrid::new(gpu(), config(8, 1, 100_000)),
        Err(GpuError::InvalidArgument(_))
    ));
    assert!(GpuCameraGrid::new(gpu(), config(2, 4, 8)).is_ok());
}
