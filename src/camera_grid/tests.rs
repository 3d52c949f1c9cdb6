//! Camera-grid build and trace against the BVH oracle.
//!
//! The grid is conservative and shares the intersection code and hit rule
//! with the BVH, so every test demands bit-for-bit equal hit buffers (ties
//! on shared edges resolve by the hit rule identically in both).

use super::*;
use crate::reference::test_support::{random_in_cube, random_soup};
use crate::reference::Bvh;
use glam::Vec3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

const NEAR_CLIP: f32 = 1e-3;

fn params(tile_size: u32, slice_count: u32, spacing: SliceSpacing) -> GridParams {
    GridParams {
        tile_size,
        slice_count,
        spacing,
        near_clip: NEAR_CLIP,
    }
}

fn default_params() -> GridParams {
    params(8, 16, SliceSpacing::Geometric)
}

fn camera(eye: Vec3, target: Vec3, width: u32, height: u32) -> PinholeProjection {
    PinholeProjection::look_at(eye, target, Vec3::Y, 60f32.to_radians(), width, height).unwrap()
}

fn set_of(triangles: &[[Vec3; 3]], double_sided: bool) -> TriangleSet {
    TriangleSet::new(triangles, &vec![double_sided; triangles.len()]).unwrap()
}

/// Traces the grid and checks every pixel against the BVH; returns the output
/// and the number of pixels that hit something.
fn assert_matches_bvh<P: Projection>(
    grid: &CameraGrid<P>,
    set: &TriangleSet,
) -> (TraceOutput, usize) {
    let output = grid.trace();
    let bvh = Bvh::build(set);
    let p = grid.projection();
    let mut hits = 0;
    for y in 0..p.height() {
        for x in 0..p.width() {
            let dir = p.pixel_ray(x, y);
            let expected = bvh.closest_hit(
                p.eye(),
                dir,
                grid.ray_t_min(dir),
                f32::INFINITY,
                CullMode::SingleSidedBackFaces,
            );
            let got = output.hits[(y * p.width() + x) as usize];
            assert_eq!(got, expected, "pixel ({x}, {y}), dir {dir}");
            hits += got.is_hit() as usize;
        }
    }
    (output, hits)
}

fn build_and_check<P: Projection>(
    projection: P,
    set: &TriangleSet,
    params: GridParams,
) -> (BuildStats, usize) {
    let grid = CameraGrid::build(projection, set, params).unwrap();
    assert_ranges_consistent(&grid);
    let (_, hits) = assert_matches_bvh(&grid, set);
    (grid.stats(), hits)
}

/// Sorted keys, ranges covering exactly the pairs, and ids ascending per cell.
fn assert_ranges_consistent<P: Projection>(grid: &CameraGrid<P>) {
    let pairs = grid.pairs();
    assert!(pairs
        .windows(2)
        .all(|w| (w[0].key, w[0].triangle) < (w[1].key, w[1].triangle)));
    let mut covered = 0;
    for (key, range) in grid.cell_ranges().iter().enumerate() {
        for pair in &pairs[range.start as usize..range.end as usize] {
            assert_eq!(pair.key as usize, key);
        }
        covered += range.end - range.start;
    }
    assert_eq!(covered as usize, pairs.len());
    assert_eq!(grid.stats().pairs as usize, pairs.len());
    // Each triangle's pairs are exactly the tiles of its span, in its first slice.
    let dims = grid.dims();
    let mut pairs_per_triangle = vec![0u32; grid.spans().len()];
    for pair in pairs {
        let span = grid.spans()[pair.triangle as usize].expect("only binned triangles emit pairs");
        let tile = pair.key / dims.slices();
        let (tile_x, tile_y, slice) = (
            tile % dims.tiles_x(),
            tile / dims.tiles_x(),
            pair.key % dims.slices(),
        );
        let inside = |v: u32, [lo, hi]: [u32; 2]| lo <= v && v <= hi;
        assert!(
            inside(tile_x, span.tile_x())
                && inside(tile_y, span.tile_y())
                && slice == span.slice()[0]
        );
        pairs_per_triangle[pair.triangle as usize] += 1;
    }
    for (span, count) in grid.spans().iter().zip(pairs_per_triangle) {
        assert_eq!(span.map_or(0, |s| s.tile_count()), count);
    }
}

#[test]
fn random_soups_match_bvh() {
    let mut rng = StdRng::seed_from_u64(21);
    for (size, spacing) in [
        (300, SliceSpacing::Uniform),
        (2000, SliceSpacing::Geometric),
        (1000, SliceSpacing::Adaptive),
    ] {
        let set = random_soup(&mut rng, size, 0.3);
        let cam = camera(Vec3::new(0.4, 0.7, 3.5), Vec3::ZERO, 48, 40);
        let (stats, hits) = build_and_check(cam, &set, params(8, 16, spacing));
        assert!(
            hits > 48 * 40 / 8,
            "soup of {size} should be in view ({hits} hits)"
        );
        assert!(stats.binned_triangles > 0 && stats.binned_triangles < size as u32);
    }
}

#[test]
fn closed_mesh_outside_and_inside() {
    let sphere = crate::reference::shapes::icosphere(Vec3::new(0.0, 0.0, -3.0), 1.0, 2);
    let single = set_of(&sphere, false);
    let cam = camera(Vec3::new(0.5, 0.5, 0.0), Vec3::new(0.0, 0.0, -3.0), 40, 40);
    let (stats, hits) = build_and_check(cam, &single, default_params());
    assert!(hits > 300, "sphere fills part of the view ({hits})");
    assert!(
        (stats.binned_triangles as usize) < sphere.len() * 2 / 3,
        "back half culled ({} of {})",
        stats.binned_triangles,
        sphere.len()
    );

    // From inside, a single-sided sphere shows only back faces: nothing binned, nothing hit.
    let inside = camera(Vec3::new(0.1, 0.2, -3.1), Vec3::new(0.0, 0.0, -4.0), 32, 32);
    let (stats, hits) = build_and_check(inside, &single, default_params());
    assert_eq!((stats.binned_triangles, hits), (0, 0));
    // Double-sided, every ray from inside a closed mesh hits it.
    let double = set_of(&sphere, true);
    let (_, hits) = build_and_check(inside, &double, default_params());
    assert_eq!(hits, 32 * 32, "no ray escapes a watertight sphere");
}

#[test]
fn triangles_larger_than_the_screen_and_behind_the_eye() {
    let mut rng = StdRng::seed_from_u64(5);
    let tris: Vec<[Vec3; 3]> = (0..60)
        .map(|_| [(); 3].map(|_| random_in_cube(&mut rng, 100.0)))
        .collect();
    let set = TriangleSet::new(&tris, &(0..60).map(|i| i % 3 == 0).collect::<Vec<_>>()).unwrap();
    let cam = camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 32, 32);
    let (_, hits) = build_and_check(cam, &set, default_params());
    assert_eq!(
        hits,
        32 * 32,
        "huge triangles around the eye cover every pixel"
    );
}

#[test]
fn triangles_crossing_the_near_plane() {
    let mut rng = StdRng::seed_from_u64(6);
    let eye = Vec3::new(0.2, -0.1, 0.3);
    // Every triangle has a vertex behind the eye and one in front.
    let tris: Vec<[Vec3; 3]> = (0..200)
        .map(|_| {
            let behind = eye
                + Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(0.01..1.0),
                );
            let front = eye
                + Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    -rng.random_range(0.01..2.0),
                );
            [behind, front, eye + random_in_cube(&mut rng, 1.0)]
        })
        .collect();
    let set = TriangleSet::new(&tris, &(0..200).map(|i| i % 2 == 0).collect::<Vec<_>>()).unwrap();
    let cam = camera(eye, eye - Vec3::Z, 48, 48);
    for slices in [1, 8] {
        let (stats, hits) = build_and_check(cam, &set, params(8, slices, SliceSpacing::Geometric));
        assert!(hits > 48 * 48 / 2, "{hits}");
        assert!(stats.binned_triangles > 50);
    }
}

#[test]
fn camera_inside_the_scene_bounds() {
    let mut rng = StdRng::seed_from_u64(8);
    let set = random_soup(&mut rng, 3000, 0.2);
    for target in [
        Vec3::X,
        Vec3::new(-1.0, 0.3, 0.2),
        Vec3::new(0.0, -1.0, 0.1),
    ] {
        let cam = camera(Vec3::new(0.05, 0.02, -0.03), target, 40, 32);
        let (_, hits) = build_and_check(cam, &set, default_params());
        assert!(hits > 40 * 32 / 2, "{hits}");
    }
}

#[test]
fn grazing_view_over_a_tessellated_floor() {
    // A 40 x 40 quad floor at y = 0, camera just above it looking along it.
    let mut tris = Vec::new();
    let cell = 0.25;
    for i in 0..40 {
        for j in 0..40 {
            let p = |a: i32, b: i32| {
                Vec3::new((i + a - 20) as f32 * cell, 0.0, -((j + b) as f32) * cell)
            };
            tris.push([p(0, 0), p(1, 0), p(1, 1)]);
            tris.push([p(0, 0), p(1, 1), p(0, 1)]);
        }
    }
    // A triangle in a plane through the eye: edge-on, never hit.
    let eye = Vec3::new(0.1, 0.02, -0.1);
    tris.push([
        eye + Vec3::new(0.0, 0.0, -1.0),
        eye + Vec3::new(1.0, 0.0, -2.0),
        eye + Vec3::new(-1.0, 0.0, -3.0),
    ]);
    for double_sided in [false, true] {
        let set = set_of(&tris, double_sided);
        let cam = camera(eye, eye + Vec3::new(0.1, -0.01, -1.0), 48, 32);
        let grid = CameraGrid::build(cam, &set, default_params()).unwrap();
        let (output, hits) = assert_matches_bvh(&grid, &set);
        assert!(
            hits > 48 * 10,
            "lower part of the view sees the floor ({hits})"
        );
        assert!(output
            .hits
            .iter()
            .all(|h| h.triangle != tris.len() as u32 - 1));
    }
}

#[test]
fn empty_view_and_empty_set() {
    let mut rng = StdRng::seed_from_u64(9);
    let set = random_soup(&mut rng, 500, 0.3);
    // Soup is around the origin; look away from it.
    let cam = camera(Vec3::new(0.0, 0.0, 5.0), Vec3::new(0.0, 0.0, 10.0), 32, 32);
    let grid = CameraGrid::build(cam, &set, default_params()).unwrap();
    assert_eq!(grid.stats(), BuildStats::default());
    assert!(grid.slice_layout().is_none());
    assert!(grid.trace().hits.iter().all(|h| *h == RayHit::MISS));
    assert_matches_bvh(&grid, &set);

    let empty = set_of(&[], false);
    let grid = CameraGrid::build(cam, &empty, default_params()).unwrap();
    assert_eq!(grid.stats().pairs, 0);
    assert!(grid.trace().hits.iter().all(|h| *h == RayHit::MISS));
}

#[test]
fn one_tile_holding_thousands_of_triangles() {
    let mut rng = StdRng::seed_from_u64(10);
    let cam = camera(Vec3::ZERO, -Vec3::Z, 32, 32);
    // Tiny triangles seen through the pixels of tile (1, 2) at depths 1..4.
    let tris: Vec<[Vec3; 3]> = (0..4000)
        .map(|_| {
            let dir = cam.pixel_ray(rng.random_range(8..16), rng.random_range(16..24));
            let c = dir * rng.random_range(1.0..4.0);
            [(); 3].map(|_| c + random_in_cube(&mut rng, 0.01))
        })
        .collect();
    let set = TriangleSet::new(&tris, &(0..4000).map(|i| i % 2 == 1).collect::<Vec<_>>()).unwrap();
    let grid = CameraGrid::build(cam, &set, params(8, 4, SliceSpacing::Uniform)).unwrap();
    assert!(grid.stats().largest_cell >= 500, "{:?}", grid.stats());
    let (output, hits) = assert_matches_bvh(&grid, &set);
    assert!(hits > 32);
    let busy_tile_tests = output.triangles_tested[(16 * 32 + 8) as usize];
    assert!(
        busy_tile_tests > 100 && busy_tile_tests <= 8000,
        "{busy_tile_tests}"
    );
}

#[test]
fn a_tile_of_several_runs_keeps_the_nearest_hit_and_counts_every_run() {
    let mut rng = StdRng::seed_from_u64(11);
    let cam = camera(Vec3::ZERO, -Vec3::Z, 32, 32);
    // Five runs' worth of tiny triangles seen through the pixels of tile (1, 2).
    let count = 5 * WORK_ITEM_PAIRS as usize;
    let tris: Vec<[Vec3; 3]> = (0..count)
        .map(|_| {
            let dir = cam.pixel_ray(rng.random_range(8..16), rng.random_range(16..24));
            let c = dir * rng.random_range(1.0..4.0);
            [(); 3].map(|_| c + random_in_cube(&mut rng, 0.01))
        })
        .collect();
    let set = set_of(&tris, true);
    for slices in [1, 4] {
        let grid = CameraGrid::build(cam, &set, params(8, slices, SliceSpacing::Uniform)).unwrap();
        let (output, hits) = assert_matches_bvh(&grid, &set);
        assert!(hits > 32, "{slices} slices");
        let tile_key = |slice| grid.dims().cell_key(1, 2, slice) as usize;
        let tile_pairs =
            grid.cell_ranges()[tile_key(slices - 1)].end - grid.cell_ranges()[tile_key(0)].start;
        assert!(tile_pairs > 4 * WORK_ITEM_PAIRS, "{tile_pairs}");
        let tests = output.triangles_tested[(16 * 32 + 8) as usize];
        if slices == 1 {
            // No early exit within a run of one slice: every run is tested whole.
            assert_eq!(tests, tile_pairs);
        } else {
            assert!(
                tests < tile_pairs,
                "the runs stop early: {tests} of {tile_pairs}"
            );
        }
    }
}

#[test]
fn single_and_double_sided_culling() {
    let mut rng = StdRng::seed_from_u64(12);
    let soup = random_soup(&mut rng, 800, 0.3);
    let cam = camera(Vec3::new(0.0, 0.3, 3.0), Vec3::ZERO, 32, 32);
    let mut outputs = Vec::new();
    for double_sided in [false, true] {
        let set = set_of(soup.vertices(), double_sided);
        let grid = CameraGrid::build(cam, &set, default_params()).unwrap();
        let (output, _) = assert_matches_bvh(&grid, &set);
        outputs.push((output, grid.stats().binned_triangles));
    }
    let (single, double) = (&outputs[0], &outputs[1]);
    assert!(
        single.1 < double.1,
        "single-sided back faces are culled at binning"
    );
    let differing = single
        .0
        .hits
        .iter()
        .zip(&double.0.hits)
        .filter(|(a, b)| a != b)
        .count();
    assert!(differing > 0, "back faces change the image");
}

#[test]
fn tile_sizes_and_slice_counts_do_not_change_hits() {
    let mut rng = StdRng::seed_from_u64(13);
    let set = random_soup(&mut rng, 1500, 0.25);
    let cam = camera(Vec3::new(0.3, 0.2, 2.5), Vec3::ZERO, 40, 36);
    let baseline = CameraGrid::build(cam, &set, params(8, 16, SliceSpacing::Uniform)).unwrap();
    let (baseline, hits) = assert_matches_bvh(&baseline, &set);
    assert!(hits > 100);
    let total_tests = |o: &TraceOutput| o.triangles_tested.iter().map(|&n| n as u64).sum::<u64>();
    let mut tests_by_slices = Vec::new();
    for tile_size in [1, 4, 8, 16, 64] {
        for slice_count in [1, 3, 16, 64] {
            for spacing in [
                SliceSpacing::Uniform,
                SliceSpacing::Geometric,
                SliceSpacing::Adaptive,
            ] {
                let grid =
                    CameraGrid::build(cam, &set, params(tile_size, slice_count, spacing)).unwrap();
                let output = grid.trace();
                assert_eq!(
                    output.hits, baseline.hits,
                    "tile {tile_size}, {slice_count} slices, {spacing:?}"
                );
                if tile_size == 8 && spacing == SliceSpacing::Uniform {
                    tests_by_slices.push(total_tests(&output));
                }
            }
        }
    }
    // Early termination: more slices, fewer tests.
    assert!(
        tests_by_slices[2] < tests_by_slices[0],
        "{tests_by_slices:?}"
    );
}

#[test]
fn spherical_light_grid_matches_bvh() {
    let mut rng = StdRng::seed_from_u64(14);
    let set = random_soup(&mut rng, 1500, 0.2);
    // A light inside the soup sees it all around; one outside sees a small patch.
    for (light, min_hits) in [
        (Vec3::new(0.05, -0.1, 0.02), 1000),
        (Vec3::new(2.5, 1.5, 0.5), 50),
    ] {
        let projection =
            SphericalProjection::new(light, Vec3::Z, Vec3::X, -Vec3::Y, 64, 32).unwrap();
        let grid =
            CameraGrid::build(projection, &set, params(8, 8, SliceSpacing::Geometric)).unwrap();
        assert_ranges_consistent(&grid);
        let (_, hits) = assert_matches_bvh(&grid, &set);
        assert!(hits > min_hits, "{hits}");
        let stats = grid.stats();
        let all_cells = stats.binned_triangles as u64 * grid.dims().cell_count() as u64;
        assert!(
            (stats.pairs as u64) * 10 < all_cells,
            "footprints are much smaller than the sphere: {stats:?}"
        );
    }
}

#[test]
fn invalid_triangles_are_not_binned() {
    let nan = [Vec3::splat(f32::NAN); 3];
    let good = [
        Vec3::new(-1.0, -1.0, -2.0),
        Vec3::new(1.0, -1.0, -2.0),
        Vec3::new(0.0, 1.0, -2.0),
    ];
    let degenerate = [Vec3::new(0.0, 0.0, -2.0); 3];
    let set = set_of(&[nan, degenerate, good], false);
    let cam = camera(Vec3::ZERO, -Vec3::Z, 16, 16);
    let grid = CameraGrid::build(cam, &set, default_params()).unwrap();
    assert_eq!(grid.stats().binned_triangles, 1);
    assert!(grid.pairs().iter().all(|p| p.triangle == 2));
    let (_, hits) = assert_matches_bvh(&grid, &set);
    assert!(hits > 16);
}

#[test]
fn invalid_parameters_are_errors() {
    let set = set_of(&[], false);
    let cam = camera(Vec3::ZERO, -Vec3::Z, 16, 16);
    let build = |p: GridParams| CameraGrid::build(cam, &set, p).map(|_| ()).unwrap_err();
    assert_eq!(
        build(GridParams {
            tile_size: 0,
            ..default_params()
        }),
        CameraGridError::ZeroTileSize
    );
    assert_eq!(
        build(GridParams {
            slice_count: 0,
            ..default_params()
        }),
        CameraGridError::ZeroSliceCount
    );
    assert_eq!(
        build(GridParams {
            near_clip: 0.0,
            ..default_params()
        }),
        CameraGridError::InvalidNearClip(0.0)
    );
    assert!(matches!(
        build(GridParams {
            near_clip: f32::NAN,
            ..default_params()
        }),
        CameraGridError::InvalidNearClip(_)
    ));
    let huge = camera(Vec3::ZERO, -Vec3::Z, 1 << 16, 1 << 16);
    assert_eq!(
        CameraGrid::build(huge, &set, params(1, 2, SliceSpacing::Uniform))
            .map(|_| ())
            .unwrap_err(),
        CameraGridError::TooManyCells { cells: 1 << 33 }
    );
}

#[test]
fn slice_of_is_monotone_and_clamped() {
    for spacing in [SliceSpacing::Uniform, SliceSpacing::Geometric] {
        let layout = SliceLayout::new(0.5, 8.0, 4, spacing);
        assert_eq!(layout.slice_of(0.0), 0);
        assert_eq!(layout.slice_of(0.5), 0);
        assert_eq!(layout.slice_of(8.0), 3);
        assert_eq!(layout.slice_of(1e30), 3);
        assert_eq!(layout.slice_of(f32::NAN), 0);
        let mut previous = 0;
        for i in 0..10_000 {
            let s = layout.slice_of(0.5 + i as f32 * 7.5 / 10_000.0);
            assert!(s >= previous);
            previous = s;
        }
        assert_eq!(previous, 3);
    }
    // Uniform boundaries at 0.5 + k·1.875; geometric at 0.5·16^(k/4) = 0.5, 1, 2, 4, 8.
    let uniform = SliceLayout::new(0.5, 8.0, 4, SliceSpacing::Uniform);
    assert_eq!((uniform.slice_of(2.3), uniform.slice_of(2.4)), (0, 1));
    let geometric = SliceLayout::new(0.5, 8.0, 4, SliceSpacing::Geometric);
    assert_eq!(
        [0.9, 1.1, 1.9, 2.1, 3.9, 4.1].map(|d| geometric.slice_of(d)),
        [0, 1, 1, 2, 2, 3]
    );
}

/// Asserts that whenever a pixel ray hits a triangle at all (not only the
/// closest), that triangle is binned in the pixel's tile at the slice of the
/// hit depth; returns the number of hits checked.
fn assert_every_hit_in_its_cells(grid: &CameraGrid<PinholeProjection>, set: &TriangleSet) -> usize {
    let cam = grid.projection();
    let layout = grid.slice_layout().expect("something is in view");
    let tile = grid.params.tile_size;
    let mut checked = 0;
    for y in 0..cam.height() {
        for x in 0..cam.width() {
            let dir = cam.pixel_ray(x, y);
            let t_min = grid.ray_t_min(dir);
            for id in 0..set.len() as u32 {
                let cull = CullMode::SingleSidedBackFaces;
                let Some(hit) = set.intersect(id, cam.eye(), dir, t_min, f32::INFINITY, cull)
                else {
                    continue;
                };
                let span = grid.spans()[id as usize].expect("a hit triangle is binned");
                let slice = layout.slice_of(hit.t * cam.depth_per_unit_t(dir));
                let inside = |v: u32, [lo, hi]: [u32; 2]| lo <= v && v <= hi;
                assert!(
                    inside(x / tile, span.tile_x())
                        && inside(y / tile, span.tile_y())
                        && inside(slice, span.slice()),
                    "triangle {id} hit at pixel ({x}, {y}) slice {slice} outside {span:?}"
                );
                checked += 1;
            }
        }
    }
    checked
}

#[test]
fn every_hit_lies_in_its_triangles_cells() {
    let mut rng = StdRng::seed_from_u64(15);
    let set = random_soup(&mut rng, 300, 0.6);
    for (eye, spacing) in [
        (Vec3::new(0.2, 0.1, 2.5), SliceSpacing::Uniform),
        (Vec3::new(0.0, 0.1, 0.2), SliceSpacing::Geometric),
    ] {
        let cam = camera(eye, Vec3::new(0.0, 0.0, -1.0), 32, 32);
        let grid = CameraGrid::build(cam, &set, params(4, 32, spacing)).unwrap();
        assert!(assert_every_hit_in_its_cells(&grid, &set) > 1000);
    }
}

#[test]
fn hits_on_a_slice_boundary_stay_in_the_triangles_cells() {
    // Camera-facing triangles at depths 1, 2 and 3 with 2 uniform slices: without
    // the depth padding the slice boundary would sit exactly at depth 2, and hit
    // depths rounded to just below 2 would fall outside the middle triangle's slice.
    let big = |z: f32| {
        [
            Vec3::new(-9.0, -9.0, z),
            Vec3::new(9.0, -9.0, z),
            Vec3::new(0.0, 9.0, z),
        ]
    };
    let set = set_of(&[big(-1.0), big(-2.0), big(-3.0)], true);
    let cam = PinholeProjection::new(Vec3::ZERO, -Vec3::Z, Vec3::X, Vec3::Y, 0.7, 32, 32).unwrap();
    let grid = CameraGrid::build(cam, &set, params(4, 2, SliceSpacing::Uniform)).unwrap();
    assert_eq!(assert_every_hit_in_its_cells(&grid, &set), 3 * 32 * 32);
    assert_matches_bvh(&grid, &set);
}

/// A projection that breaks the [`Projection`] contract, to check the build
/// rejects it without panicking.
struct BrokenProjection {
    width: u32,
    height: u32,
}

impl Projection for BrokenProjection {
    fn eye(&self) -> Vec3 {
        Vec3::ZERO
    }
    fn width(&self) -> u32 {
        self.width
    }
    fn height(&self) -> u32 {
        self.height
    }
    fn project(&self, _p: Vec3) -> Option<ScreenPoint> {
        None
    }
    fn pixel_ray(&self, _x: u32, _y: u32) -> Vec3 {
        -Vec3::Z
    }
    fn depth_per_unit_t(&self, _dir: Vec3) -> f32 {
        1.0
    }
    /// Inverted rectangle, NaN depth.
    fn footprint(&self, _triangle: &[Vec3; 3], _near_clip: f32) -> Option<Footprint> {
        Some(Footprint {
            x_min: 5.0,
            x_max: 1.0,
            y_min: 0.0,
            y_max: 1.0,
            depth_min: f32::NAN,
            depth_max: 2.0,
        })
    }
}

#[test]
fn contract_breaking_projections_do_not_panic() {
    let set = set_of(
        &[[
            Vec3::new(-1.0, -1.0, -2.0),
            Vec3::new(1.0, -1.0, -2.0),
            Vec3::new(0.0, 1.0, -2.0),
        ]],
        true,
    );
    let empty = BrokenProjection {
        width: 0,
        height: 8,
    };
    assert_eq!(
        CameraGrid::build(empty, &set, default_params())
            .map(|_| ())
            .unwrap_err(),
        CameraGridError::EmptyImage {
            width: 0,
            height: 8
        }
    );
    let broken = BrokenProjection {
        width: 8,
        height: 8,
    };
    let grid = CameraGrid::build(broken, &set, default_params()).unwrap();
    assert_eq!(
        grid.stats().binned_triangles,
        0,
        "malformed footprints are dropped"
    );
    assert!(grid.trace().hits.iter().all(|h| !h.is_hit()));
}

#[test]
fn identical_triangles_tie_to_the_smallest_id() {
    let tri = [
        Vec3::new(-1.0, -1.0, -2.0),
        Vec3::new(1.0, -1.0, -2.0),
        Vec3::new(0.0, 1.0, -2.0),
    ];
    let mut tris = vec![[Vec3::splat(f32::NAN); 3]; 3];
    tris.extend(vec![tri; 50]);
    let set = set_of(&tris, false);
    let cam = camera(Vec3::new(0.1, 0.0, 0.0), Vec3::new(0.0, 0.0, -2.0), 32, 32);
    let grid = CameraGrid::build(cam, &set, default_params()).unwrap();
    let (output, hits) = assert_matches_bvh(&grid, &set);
    assert!(hits > 100);
    assert!(output
        .hits
        .iter()
        .filter(|h| h.is_hit())
        .all(|h| h.triangle == 3));
}

#[test]
fn adaptive_boundaries_split_the_histogram_at_running_quantiles() {
    let (near, far) = (0.5f32, 8.0f32);
    let step = depth_bin_step(near, far);
    let edge = |bin: u32| f32::from_bits(near.to_bits() + bin * step);
    let bins = DEPTH_BINS as usize;
    // Empty: every boundary but the first at far.
    let empty = adaptive_boundaries(&vec![0; bins], near, far, 4);
    assert_eq!(empty, vec![near, far, far, far, far]);
    // One slice: no inner boundary.
    assert_eq!(
        adaptive_boundaries(&vec![7; bins], near, far, 1),
        vec![near, far]
    );
    // Even weights: equal bin counts per slice.
    let even = adaptive_boundaries(&vec![3; bins], near, far, 4);
    assert_eq!(even, vec![near, edge(256), edge(512), edge(768), far]);
    // A crowded bin takes one slice; the rest share what is left.
    let mut spike = vec![1u32; bins];
    spike[100] = 10_000;
    let b = adaptive_boundaries(&spike, near, far, 4);
    assert_eq!(b[1], edge(101), "{b:?}");
    assert!(b[2] > b[1] && b[3] > b[2] && b[3] < far, "{b:?}");
    // All in one bin: one closed slice, the others empty at far.
    let mut single = vec![0u32; bins];
    single[10] = 5;
    assert_eq!(
        adaptive_boundaries(&single, near, far, 3),
        vec![near, edge(11), far, far]
    );
    // Boundaries never decrease, whatever the weights (also when sums wrap).
    let mut rng = StdRng::seed_from_u64(5);
    for _ in 0..50 {
        let h: Vec<u32> = (0..bins)
            .map(|_| rng.random_range(0..4) * rng.random::<u32>() / 3)
            .collect();
        let count = rng.random_range(1..40);
        let b = adaptive_boundaries(&h, near, far, count);
        assert_eq!(
            (b.len(), b[0], b[count as usize]),
            (count as usize + 1, near, far)
        );
        assert!(b.windows(2).all(|w| w[0] <= w[1]), "{b:?}");
    }
}

#[test]
fn depth_bins_are_monotone_and_match_their_edges() {
    let (near, far) = (1e-3f32, 400.0f32);
    let step = depth_bin_step(near, far);
    assert_eq!(depth_bin(near, near, step), 0);
    assert_eq!(depth_bin(0.0, near, step), 0);
    assert_eq!(depth_bin(f32::NAN, near, step), 0);
    assert_eq!(depth_bin(far, near, step), DEPTH_BINS - 1);
    assert_eq!(depth_bin(f32::INFINITY, near, step), DEPTH_BINS - 1);
    let mut last = 0;
    for i in 0..20_000 {
        let d = near * (far / near).powf(i as f32 / 20_000.0);
        let bin = depth_bin(d, near, step);
        assert!(bin >= last);
        last = bin;
        // The edge of a depth's bin is at or below it, the next edge above it.
        let edge = |b: u32| depth_bin_edge(b, near, far, step);
        assert!(edge(bin) <= d && (bin + 1 == DEPTH_BINS || d < edge(bin + 1)));
    }
    // Same near and far: one bin step, depths beyond far in the last bin.
    assert_eq!(depth_bin_step(2.0, 2.0), 1);
    assert_eq!(depth_bin(3.0, 2.0, 1), DEPTH_BINS - 1);
}

#[test]
fn adaptive_slices_thin_where_geometry_crowds() {
    // 300 specks between depth 2 and 3 and one triangle at depth 100: uniform slices put
    // every speck in the first slice, adaptive ones spread them over all slices.
    let mut rng = StdRng::seed_from_u64(8);
    let mut triangles: Vec<[Vec3; 3]> = (0..300)
        .map(|_| {
            let c = Vec3::new(
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.6..0.6),
                -rng.random_range(2.0..3.0),
            );
            [
                c,
                c + Vec3::new(0.3, 0.0, 0.0),
                c + Vec3::new(0.0, 0.3, 0.0),
            ]
        })
        .collect();
    triangles.push([
        Vec3::new(-500.0, -500.0, -100.0),
        Vec3::new(500.0, -500.0, -100.0),
        Vec3::new(0.0, 500.0, -100.0),
    ]);
    let set = set_of(&triangles, true);
    let cam = camera(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), 48, 48);
    let tests = |spacing| {
        let grid = CameraGrid::build(cam, &set, params(8, 8, spacing)).unwrap();
        let (output, hits) = assert_matches_bvh(&grid, &set);
        assert_eq!(
            hits,
            48 * 48,
            "{spacing:?}: the far triangle fills the view"
        );
        let slices: Vec<u32> = grid
            .spans()
            .iter()
            .flatten()
            .map(|s| s.slice()[0])
            .collect();
        let used = (0..8).filter(|s| slices.contains(s)).count();
        (output.triangles_tested.iter().sum::<u32>(), used)
    };
    let (uniform, uniform_slices) = tests(SliceSpacing::Uniform);
    let (adaptive, adaptive_slices) = tests(SliceSpacing::Adaptive);
    assert_eq!(
        uniform_slices, 2,
        "uniform: the specks' slice and the far one"
    );
    assert!(
        adaptive_slices >= 6,
        "adaptive: {adaptive_slices} slices used"
    );
    assert!(
        2 * adaptive < uniform,
        "tests: adaptive {adaptive}, uniform {uniform}"
    );
}
