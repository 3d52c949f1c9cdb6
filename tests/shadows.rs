//! Shadow rays through the light grids against the CPU BVH's any-hit
//! (`gridrt::internals::reference::shadow`), under the tie rule of `common::shadows`.

mod common;

use common::shadows::{check_shadows, ShadowCounts};
use common::{gpu, ScratchDir};
use gridrt::internals::camera_grid::{Sidedness, SliceSpacing, TraceVariant};
use gridrt::internals::shadow::ShadowOptions;
use gridrt::render::{Frame, RenderOptions, Renderer};
use gridrt::scene::Scene;

const SIZE: u32 = 64;

fn load(name: &str, toml: &str) -> Scene {
    let dir = ScratchDir::new("shadows");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, toml).unwrap();
    Scene::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// A scene: camera at `eye` looking at `target`, `objects` and `lights` as TOML tables.
/// Materials "two" and "one" are double-sided (the default), "front" single-sided.
fn scene(name: &str, eye: [f32; 3], target: [f32; 3], body: &str) -> Scene {
    load(
        name,
        &format!(
            "[camera]\neye = {eye:?}\ntarget = {target:?}\nfov_degrees = 60\n\
             [[materials]]\nname = \"two\"\ndouble_sided = true\n\
             [[materials]]\nname = \"one\"\n\
             [[materials]]\nname = \"front\"\ndouble_sided = false\n{body}"
        ),
    )
}

fn point(position: [f32; 3]) -> String {
    format!("[[lights]]\nkind = \"point\"\nposition = {position:?}\nintensity = 10\n")
}

const FLOOR: &str =
    "[[objects]]\nplane = { size = [8, 8], subdivisions = 4 }\nmaterial = \"one\"\n";
const BOX: &str =
    "[[objects]]\nbox = { size = [1, 1, 1] }\ntranslate = [0, 0.5, 0]\nmaterial = \"one\"\n";
const BALL: &str = "[[objects]]\nsphere = { radius = 0.5, segments = 24, rings = 12 }\ntranslate = [1.5, 0.5, 0.5]\nmaterial = \"one\"\n";

struct Checked {
    frame: Frame,
    /// (pixel, light) pairs the reference lights.
    lit: usize,
    /// (pixel, light) pairs that cast a shadow ray but are occluded.
    shadowed: usize,
}

fn render(scene: &Scene, shadows: ShadowOptions) -> Frame {
    let options = RenderOptions {
        width: SIZE,
        height: SIZE,
        shadows,
        ..Default::default()
    };
    Renderer::new(gpu(), options)
        .unwrap()
        .render(scene, 0.0)
        .unwrap()
}

/// Renders `scene` and compares every pixel's and light's visibility with the reference.
fn check(name: &str, scene: &Scene, shadows: ShadowOptions) -> Checked {
    check_frame(name, scene, render(scene, shadows))
}

/// `check`, and both trace variants (shadow and primary) give the same hits and shadow mask.
fn check_variants(name: &str, scene: &Scene, shadows: ShadowOptions) -> Checked {
    let frame = render(scene, shadows);
    for variant in [TraceVariant::Staged, TraceVariant::Direct] {
        let other = Renderer::new(
            gpu(),
            RenderOptions {
                width: SIZE,
                height: SIZE,
                shadows: ShadowOptions {
                    trace_variant: Some(variant),
                    ..shadows
                },
                trace_variant: Some(variant),
                ..Default::default()
            },
        )
        .unwrap()
        .render(scene, 0.0)
        .unwrap();
        assert!(
            other.aovs.shadow == frame.aovs.shadow && other.aovs.prim == frame.aovs.prim,
            "{name}: the {} trace variant gives another image",
            variant.name()
        );
    }
    check_frame(name, scene, frame)
}

fn check_frame(name: &str, scene: &Scene, frame: Frame) -> Checked {
    let ShadowCounts { lit, shadowed } = check_shadows(name, scene, &frame);
    Checked {
        frame,
        lit,
        shadowed,
    }
}

fn default_check(name: &str, scene: &Scene) -> Checked {
    check(name, scene, ShadowOptions::default())
}

#[test]
fn light_outside_the_scene_casts_shadows_of_box_and_ball() {
    let body = format!("{FLOOR}{BOX}{BALL}{}", point([6.0, 9.0, 5.0]));
    let c = check_variants(
        "outside",
        &scene("outside", [0.0, 4.0, 7.0], [0.0, 0.0, 0.0], &body),
        ShadowOptions::default(),
    );
    assert!(
        c.lit > 1000 && c.shadowed > 20,
        "lit {} shadowed {}",
        c.lit,
        c.shadowed
    );
}

#[test]
fn light_inside_the_bounds_between_objects() {
    let body = format!("{FLOOR}{BOX}{BALL}{}", point([0.9, 0.6, 0.2]));
    let c = default_check(
        "inside",
        &scene("inside", [-1.0, 3.0, 6.0], [0.5, 0.0, 0.0], &body),
    );
    assert!(
        c.lit > 500 && c.shadowed > 100,
        "lit {} shadowed {}",
        c.lit,
        c.shadowed
    );
}

#[test]
fn light_inside_a_closed_room_sees_all_around_including_its_poles() {
    // A closed double-sided room; the rays surround the light, their mean cancels and the
    // floor straight below lies on the pole of the light grid's mapping.
    let room =
        "[[objects]]\nbox = { size = [6, 4, 6] }\ntranslate = [0, 2, 0]\nmaterial = \"two\"\n";
    let body = format!("{room}{BOX}{BALL}{}", point([0.0, 2.5, 0.0]));
    let room = scene("room", [2.5, 3.5, 2.8], [0.0, 0.5, 0.0], &body);
    // Adaptive slices (the default) and uniform ones, each against the reference.
    for spacing in [SliceSpacing::Adaptive, SliceSpacing::Uniform] {
        let options = ShadowOptions {
            slice_spacing: spacing,
            ..Default::default()
        };
        let c = check("room", &room, options);
        assert!(
            c.lit > 2000 && c.shadowed > 100,
            "{spacing:?}: lit {} shadowed {}",
            c.lit,
            c.shadowed
        );
        assert!(
            c.frame.aovs.prim.iter().all(|&p| p != u32::MAX),
            "the room is closed"
        );
    }
}

#[test]
fn light_just_above_a_surface_and_far_away() {
    // Close: the light 1/64 above the floor next to the box. Far: a thousand units away,
    // all rays within a few milliradians.
    for (name, light) in [
        ("close", [0.8, 1.0 / 64.0, 0.0]),
        ("far", [600.0, 800.0, 300.0]),
    ] {
        let body = format!("{FLOOR}{BOX}{BALL}{}", point(light));
        let c = default_check(name, &scene(name, [0.0, 4.0, 7.0], [0.0, 0.0, 0.0], &body));
        assert!(
            c.lit > 300 && c.shadowed > 20,
            "{name}: lit {} shadowed {}",
            c.lit,
            c.shadowed
        );
    }
}

#[test]
fn crowded_tiles_are_split_into_chunks_of_r() {
    // An 8x8 light grid is a single tile: every ray crowds into it.
    let body = format!("{FLOOR}{BOX}{BALL}{}", point([3.0, 6.0, 4.0]));
    let s = scene("crowded", [0.0, 4.0, 7.0], [0.0, 0.0, 0.0], &body);
    // r = 5: the direct trace's invocations take four rays each, so one holds a single ray.
    for r in [5, 64, 256] {
        let options = ShadowOptions {
            light_grid_size: [8, 8],
            chunk_rays: r,
            ..Default::default()
        };
        let c = check_variants("crowded", &s, options);
        let stats = c.frame.stats.lights[0];
        assert!(stats.shadow_rays > 1500, "{stats:?}");
        assert_eq!(stats.chunks, stats.shadow_rays.div_ceil(r), "{stats:?}");
        // One tile of eight slices (a triangle is listed in its first slice only).
        assert!(
            (1..=8).contains(&stats.non_empty_light_cells),
            "one tile: {stats:?}"
        );
    }
}

#[test]
fn a_light_tile_of_several_triangle_ranges_is_traced_whole() {
    // A double-sided ball of 16k triangles in a single light-grid tile: its pairs span
    // several of the trace's triangle ranges (4096 pairs), each a workgroup of its own.
    let ball = "[[objects]]\nsphere = { radius = 0.5, segments = 128, rings = 64 }\n\
                translate = [0, 1, 0]\nmaterial = \"two\"\n";
    let body = format!("{FLOOR}{ball}{}", point([0.5, 4.0, 1.0]));
    let s = scene("ranges", [0.0, 3.0, 4.0], [0.0, 0.5, 0.0], &body);
    let options = ShadowOptions {
        light_grid_size: [8, 8],
        ..Default::default()
    };
    let c = check_variants("ranges", &s, options);
    let stats = c.frame.stats.lights[0];
    assert!(stats.light_grid_pairs > 3 * 4096, "{stats:?}");
    assert!(
        c.lit > 0 && c.shadowed > 0,
        "{} lit, {} shadowed",
        c.lit,
        c.shadowed
    );
}

#[test]
fn algorithm_1_chunks_match_the_cpu_model() {
    use gridrt::internals::shadow::shadow_reorder::chunk_starts;
    let body = format!("{FLOOR}{BOX}{BALL}{}", point([2.0, 5.0, 3.0]));
    let s = scene("chunks", [0.0, 4.0, 7.0], [0.0, 0.0, 0.0], &body);
    let options = RenderOptions {
        width: SIZE,
        height: SIZE,
        shadows: ShadowOptions {
            light_grid_size: [32, 32],
            chunk_rays: 16,
            ..Default::default()
        },
        ..Default::default()
    };
    let mut renderer = Renderer::new(gpu(), options).unwrap();
    let frame = renderer.render(&s, 0.0).unwrap();
    let [count, ray_pixels, ray_tiles, keys, pixels, starts] = renderer.shadows().reorder_buffers();
    let rays = common::read_u32(count, 1)[0] as usize;
    assert_eq!(rays as u32, frame.stats.lights[0].shadow_rays);
    let keys = common::read_u32(keys, rays);
    let pixels = common::read_u32(pixels, rays);
    // The counting sort against a CPU stable sort of the rays' (tile, pixel) pairs: the same
    // tiles in the same places, each tile with the same pixels (in any order: the trace
    // tests each ray on its own).
    let mut expected: Vec<(u32, u32)> = common::read_u32(ray_tiles, rays)
        .into_iter()
        .zip(common::read_u32(ray_pixels, rays))
        .collect();
    expected.sort_by_key(|&(tile, _)| tile);
    assert_eq!(
        keys,
        expected.iter().map(|&(tile, _)| tile).collect::<Vec<_>>()
    );
    let mut sorted: Vec<(u32, u32)> = keys.iter().copied().zip(pixels).collect();
    sorted.sort_unstable();
    expected.sort_unstable();
    assert_eq!(sorted, expected);
    let chunks = frame.stats.lights[0].chunks as usize;
    assert_eq!(common::read_u32(starts, chunks), chunk_starts(&keys, 16));
    assert!(chunks > 16, "several tiles and chunks ({chunks})");
}

#[test]
fn spotlight_covering_part_of_the_view_and_one_that_sees_nothing() {
    let spot =
        "[[lights]]\nkind = \"spot\"\nposition = [0.5, 4, 1]\ndirection = [-0.3, -1, -0.2]\n\
                intensity = 30\nouter_cone_degrees = 25\ninner_cone_degrees = 15\n";
    let body = format!("{FLOOR}{BOX}{BALL}{spot}");
    let c = default_check(
        "spot",
        &scene("spot", [0.0, 4.0, 7.0], [0.0, 0.0, 0.0], &body),
    );
    assert!(
        c.lit > 200 && c.shadowed > 5,
        "lit {} shadowed {}",
        c.lit,
        c.shadowed
    );
    assert!(
        c.lit < (SIZE * SIZE) as usize / 2,
        "the cone covers part of the view"
    );
    let away = "[[lights]]\nkind = \"spot\"\nposition = [0, 3, 0]\ndirection = [0, 1, 0]\n\
                intensity = 30\nouter_cone_degrees = 20\n";
    let body = format!("{FLOOR}{BOX}{away}");
    let c = default_check(
        "spot away",
        &scene("away", [0.0, 4.0, 7.0], [0.0, 0.0, 0.0], &body),
    );
    assert_eq!(c.lit, 0);
    assert_eq!(c.frame.stats.lights[0].shadow_rays, 0);
    assert_eq!(c.frame.stats.lights[0].chunks, 0);
}

#[test]
fn thirty_four_lights_in_one_frame() {
    // More than 32: the shadow mask takes two words per pixel.
    let mut body = format!("{FLOOR}{BOX}{BALL}");
    for i in 0..34 {
        let a = i as f32 * 0.7;
        body += &point([3.5 * a.cos(), 0.6 + 0.25 * (i % 9) as f32, 3.5 * a.sin()]);
    }
    let c = default_check(
        "many",
        &scene("many", [0.0, 5.0, 6.0], [0.0, 0.0, 0.0], &body),
    );
    assert_eq!(c.frame.stats.lights.len(), 34);
    assert!(c.frame.stats.lights.iter().all(|l| l.shadow_rays > 0));
    assert!(c.shadowed > 1000, "shadowed {}", c.shadowed);
    assert!((0..(SIZE * SIZE) as usize).any(|p| c.frame.aovs.light_sees(p, 33)));
}

#[test]
fn grazing_light_on_a_plane_shows_no_acne() {
    for scale in [1e-2f32, 1.0, 1e3] {
        let s = |v: f32| v * scale;
        let body = format!(
            "[[objects]]\nplane = {{ size = [{}, {}], subdivisions = 8 }}\nmaterial = \"one\"\n{}",
            s(8.0),
            s(8.0),
            point([s(-40.0), s(0.05), s(1.0)]),
        );
        let name = format!("grazing {scale}");
        let c = default_check(
            &name,
            &scene("grazing", [0.0, s(3.0), s(5.0)], [0.0, 0.0, 0.0], &body),
        );
        assert_eq!(c.shadowed, 0, "{name}: nothing occludes a lone plane");
        assert!(c.lit > 1500, "{name}: lit {}", c.lit);
    }
}

/// A quad standing between the camera and a light behind it, over the floor, each of its
/// material.
fn quad_scene(name: &str, floor_material: &str, quad_material: &str) -> Scene {
    let floor = FLOOR.replace("\"one\"", &format!("\"{floor_material}\""));
    let quad = format!(
        "[[objects]]\nplane = {{ size = [2, 2] }}\nrotate = [90, 0, 0]\n\
         translate = [0, 1.2, 0]\nmaterial = \"{quad_material}\"\n"
    );
    let body = format!("{floor}{quad}{}", point([0.3, 2.0, -2.5]));
    scene(name, [0.0, 2.0, 5.0], [0.0, 0.8, 0.0], &body)
}

#[test]
fn double_sided_quad_lit_from_behind_shadows_the_floor_but_not_its_front() {
    let c = default_check("quad", &quad_scene("quad", "one", "two"));
    assert!(
        c.shadowed > 50,
        "the quad shadows the floor ({})",
        c.shadowed
    );
}

/// The quad lit from behind over a single-sided floor, the quad of `material`.
fn sides_scene(quad_material: &str) -> Scene {
    quad_scene("sides", "front", quad_material)
}

#[test]
fn over_a_single_sided_floor_a_quad_lit_from_behind_shadows_only_if_double_sided() {
    // A single-sided quad: the light sees only its back, so nothing occludes (every
    // triangle single-sided: the light grid and the traces are compiled for that case). A
    // double-sided one shadows the floor (the scene mixes both kinds: each triangle's flags
    // decide; compiled as single-sided, the trace would miss the quad's back). With both
    // double-sided: the test above.
    for (quad_material, shadows) in [("front", false), ("two", true)] {
        let name = format!("{quad_material} quad over a single-sided floor");
        let c = check_variants(&name, &sides_scene(quad_material), ShadowOptions::default());
        assert_eq!(c.shadowed > 50, shadows, "{name}: shadowed {}", c.shadowed);
        assert!(c.lit > 500, "{name}: lit {}", c.lit);
    }
}

/// One renderer over scenes of every sidedness in turn (its kernels are compiled per case
/// when the geometry changes): each frame agrees with the reference.
#[test]
fn one_renderer_follows_the_sidedness_of_each_scene() {
    let mut renderer = Renderer::new(
        gpu(),
        RenderOptions {
            width: SIZE,
            height: SIZE,
            ..Default::default()
        },
    )
    .unwrap();
    for (name, scene, sidedness) in [
        ("mixed", sides_scene("two"), Sidedness::Mixed),
        ("single-sided", sides_scene("front"), Sidedness::SingleSided),
        (
            "double-sided",
            quad_scene("double", "one", "two"),
            Sidedness::DoubleSided,
        ),
        ("mixed again", sides_scene("two"), Sidedness::Mixed),
    ] {
        let frame = renderer.render(&scene, 0.0).unwrap();
        // The kernels were compiled for the case (a mixed scene is right with any of them).
        let shadows = renderer.shadows();
        assert_eq!(shadows.sidedness(), sidedness, "{name}: shadow trace");
        assert_eq!(
            shadows.light_grid().sidedness(),
            sidedness,
            "{name}: light grid"
        );
        let c = check_frame(name, &scene, frame);
        assert_eq!(
            c.shadowed > 50,
            name != "single-sided",
            "{name}: shadowed {}",
            c.shadowed
        );
    }
}

#[test]
fn occluder_thinner_than_the_ray_offset_still_shadows() {
    // A closed slab 2^-20 thick hovering over the floor: thinner than the offset, but its
    // light-facing side is met first.
    let slab = "[[objects]]\nbox = { size = [1.5, 0.00000095367431640625, 1.5] }\ntranslate = [0, 0.4, 0]\n\
                material = \"one\"\n";
    let body = format!("{FLOOR}{slab}{}", point([0.5, 3.0, 0.5]));
    let c = default_check(
        "slab",
        &scene("slab", [0.0, 3.0, 5.0], [0.0, 0.0, 0.0], &body),
    );
    assert!(c.shadowed > 50, "shadowed {}", c.shadowed);
}

#[test]
fn a_frame_whose_pixels_all_miss() {
    let body = format!("{FLOOR}{BOX}{}", point([0.0, 3.0, 0.0]));
    let c = default_check(
        "miss",
        &scene("miss", [0.0, 1.0, 7.0], [0.0, 1.0, 20.0], &body),
    );
    assert!(c.frame.aovs.prim.iter().all(|&p| p == u32::MAX));
    assert_eq!(c.frame.stats.lights[0].shadow_rays, 0);
    assert!(c.frame.aovs.shadow.iter().all(|&s| s == 0));
}

/// A renderer that drew a frame with more lights draws one with fewer: the bits of the
/// lights the new frame lacks do not survive in its mask, and its shadow counts equal a
/// fresh renderer's.
#[test]
fn fewer_lights_than_the_last_frame_leave_no_stale_bits() {
    let body = format!("{FLOOR}{BOX}");
    let two = scene(
        "two_lights",
        [0.0, 4.0, 5.0],
        [0.0, 0.0, 0.0],
        &format!(
            "{body}{}{}",
            point([2.0, 3.0, 1.0]),
            point([-2.0, 3.0, 1.0])
        ),
    );
    let one = scene(
        "one_light",
        [0.0, 4.0, 5.0],
        [0.0, 0.0, 0.0],
        &format!("{body}{}", point([2.0, 3.0, 1.0])),
    );
    let options = RenderOptions {
        width: SIZE,
        height: SIZE,
        ..Default::default()
    };
    let mut renderer = Renderer::new(gpu(), options.clone()).unwrap();
    let before = renderer.render(&two, 0.0).unwrap();
    assert!(
        before.aovs.shadow.contains(&2),
        "both lights see some points"
    );
    let after = renderer.render(&one, 0.0).unwrap();
    let fresh = Renderer::new(gpu(), options)
        .unwrap()
        .render(&one, 0.0)
        .unwrap();
    assert!(after.aovs.shadow.iter().all(|&n| n <= 1));
    assert!(after.aovs.light_mask.iter().all(|&w| w & !1 == 0));
    assert_eq!(after.aovs.shadow, fresh.aovs.shadow);
}

/// A renderer that drew a view mostly of geometry draws one mostly of sky: its shadow
/// rays are those of its own points (the fit over the camera grid's occupied tiles writes
/// no flags for the empty ones, which must not keep the last frame's), as a fresh
/// renderer's are.
#[test]
fn a_view_with_fewer_occupied_tiles_casts_only_its_own_shadow_rays() {
    let body = format!("{FLOOR}{BOX}{}", point([1.0, 3.0, 2.0]));
    let down = scene("down", [0.0, 4.0, 5.0], [0.0, 0.0, 0.0], &body);
    let up = scene("up", [0.0, 1.0, 6.0], [0.0, 2.5, 0.0], &body);
    let mut options = RenderOptions {
        width: SIZE,
        height: SIZE,
        ..Default::default()
    };
    // Tiles the rays are generated over (`MIN_LISTED_TILE_SIZE` or more).
    options.grid.tile_size = 8;
    let mut renderer = Renderer::new(gpu(), options.clone()).unwrap();
    let first = renderer.render(&down, 0.0).unwrap();
    let second = renderer.render(&up, 0.0).unwrap();
    let fresh = Renderer::new(gpu(), options)
        .unwrap()
        .render(&up, 0.0)
        .unwrap();
    let misses = |frame: &Frame| frame.aovs.prim.iter().filter(|&&p| p == u32::MAX).count();
    let pixels = (SIZE * SIZE) as usize;
    assert!(
        misses(&first) * 3 < pixels && misses(&second) * 3 > 2 * pixels,
        "the first view is two thirds geometry or more, the second two thirds sky: {} and {} \
         misses of {pixels}",
        misses(&first),
        misses(&second)
    );
    check_frame("up after down", &up, second.clone());
    assert_eq!(second.stats.lights, fresh.stats.lights);
    assert_eq!(second.aovs.shadow, fresh.aovs.shadow);
}

/// Shadow rays generated over the camera grid's occupied tiles (tiles of 4 pixels a side or
/// more) equal those generated over every pixel (smaller tiles), for tile sizes that do and
/// do not divide a workgroup, several tiles a group, both trace variants, an image whose
/// sides are no multiple of any of them, and a renderer that drew another view first.
#[test]
fn shadow_rays_over_tiles_equal_those_over_every_pixel() {
    let body = format!(
        "{FLOOR}{BOX}{BALL}{}{}",
        point([1.0, 3.0, 2.0]),
        point([-2.0, 2.0, -1.0])
    );
    let view = scene("tiles", [0.5, 1.5, 5.0], [0.0, 1.2, 0.0], &body);
    let other = scene("tiles_other", [0.0, 4.0, 5.0], [0.0, 0.0, 0.0], &body);
    let render = |tile_size: u32, tiles_per_group: u32, variant: TraceVariant| {
        let mut options = RenderOptions {
            width: 61,
            height: 47,
            tiles_per_group,
            trace_variant: Some(variant),
            ..Default::default()
        };
        options.grid.tile_size = tile_size;
        let mut renderer = Renderer::new(gpu(), options).unwrap();
        renderer.render(&other, 0.0).unwrap();
        renderer.render(&view, 0.0).unwrap()
    };
    let whole = render(3, 1, TraceVariant::Direct);
    check_frame("tiles, every pixel", &view, whole.clone());
    for (tile_size, tiles_per_group) in [(4, 1), (5, 2), (7, 1), (8, 2), (13, 1), (16, 1)] {
        for variant in [TraceVariant::Direct, TraceVariant::Staged] {
            let what = format!("tile {tile_size}, k {tiles_per_group}, {}", variant.name());
            let frame = render(tile_size, tiles_per_group, variant);
            assert_eq!(frame.aovs.prim, whole.aovs.prim, "{what}: hits");
            assert_eq!(frame.aovs.light_mask, whole.aovs.light_mask, "{what}: mask");
            assert_eq!(
                frame.stats.lights, whole.stats.lights,
                "{what}: light stats"
            );
        }
    }
}
