//! `--accel uniform|bvh`: primary and shadow rays through the per-frame uniform grid (IVW) or
//! the LBVH give the grids' frame. Per accelerator and pixel: the primary hit agrees with the
//! CPU BVH and with the grids' frame under the rule of `common::hits` (bit-identical on a
//! bit-exact adapter where the triangle is the same), the shadow mask agrees with
//! `reference::shadow` under the tie rule of `common::shadows`, and where hit and mask are
//! identical to the grids' so is the pixel's colour. Also: determinism, and frames redone
//! after the uniform grid overflows or walks need more rounds.

mod common;

use common::hits::{bit_exact_adapter, check_hit, hit_bits, pixel_test_ray};
use common::shadows::{check_shadows, ShadowCounts};
use common::{gpu, ScratchDir};
use gridrt::internals::reference::{Bvh, RayHit};
use gridrt::render::{Accel, Frame, RenderOptions, Renderer};
use gridrt::scene::Scene;

const SIZE: u32 = 64;
const ACCELS: [Accel; 3] = [Accel::Grids, Accel::Uniform, Accel::Bvh];

fn options(accel: Accel) -> RenderOptions {
    RenderOptions {
        width: SIZE,
        height: SIZE,
        accel,
        ..Default::default()
    }
}

fn render(scene: &Scene, time: f32, accel: Accel) -> Frame {
    Renderer::new(gpu(), options(accel))
        .unwrap()
        .render(scene, time)
        .unwrap()
}

fn temp_file(dir: &ScratchDir, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn load(name: &str, toml: &str) -> Scene {
    load_in(&ScratchDir::new("accel"), name, toml)
}

/// Loads `toml` from `dir`, where the files it names may be.
fn load_in(dir: &ScratchDir, name: &str, toml: &str) -> Scene {
    Scene::load(temp_file(dir, &format!("{name}.toml"), toml))
        .unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn primary_hits(frame: &Frame) -> Vec<RayHit> {
    let a = &frame.aovs;
    (0..a.prim.len())
        .map(|i| RayHit {
            t: a.depth[i],
            triangle: a.prim[i],
            u: a.barycentric[i][0],
            v: a.barycentric[i][1],
        })
        .collect()
}

fn mask_of(frame: &Frame, pixel: usize, lights: u32) -> Vec<bool> {
    (0..lights)
        .map(|l| frame.aovs.light_sees(pixel, l))
        .collect()
}

/// Renders `scene` at `time` with every accelerator and checks each frame (see the module
/// docs); returns the frames in [`ACCELS`] order and their shadow counts. `deformed`: the
/// CPU deforms the scene's vertices itself, so its corners (and hence a hit's t, u, v) may
/// differ from the GPU's by a few ulps of the coordinates, beyond `check_hit`'s bounds for
/// the same triangle; such hits are compared as `tests/render.rs` does.
fn check_accels(
    name: &str,
    scene: &Scene,
    time: f32,
    deformed: bool,
) -> Vec<(Frame, ShadowCounts)> {
    let set = common::hits::scene_triangle_set(scene, time).unwrap();
    let bvh = Bvh::build(&set);
    let projection = scene
        .frame_inputs(time)
        .camera
        .with_resolution(SIZE, SIZE)
        .projection()
        .unwrap();
    let near_clip = options(Accel::Grids).grid.near_clip;
    let lights = scene.light_count() as u32;
    let frames: Vec<(Frame, ShadowCounts)> = ACCELS
        .iter()
        .map(|&accel| {
            let what = format!("{name} {accel:?}");
            let frame = render(scene, time, accel);
            assert_eq!(frame.stats.accel, accel);
            for (i, got) in primary_hits(&frame).iter().enumerate() {
                let ray = pixel_test_ray(&projection, near_clip, i);
                let want = bvh.closest_hit(ray.origin, ray.dir, ray.t_min, ray.t_max, ray.cull);
                let close = |a: f32, b: f32, tolerance: f32| (a - b).abs() <= tolerance;
                let same_deformed = deformed
                    && got.triangle == want.triangle
                    && close(got.t, want.t, 1e-4 * want.t)
                    && close(got.u, want.u, 1e-3)
                    && close(got.v, want.v, 1e-3);
                if let (false, Err(e)) = (same_deformed, check_hit(&set, &ray, got, &want)) {
                    panic!("{what}: pixel {i} against the CPU BVH: {e}");
                }
            }
            let counts = check_shadows(&what, scene, &frame);
            if accel != Accel::Grids {
                // The object-space walks count no tests.
                assert_eq!(frame.stats.triangles_tested, 0, "{what}");
                assert_eq!(frame.stats.lights.len(), lights as usize, "{what}");
            }
            (frame, counts)
        })
        .collect();
    let grids = &frames[0].0;
    let grid_hits = primary_hits(grids);
    for ((frame, _), accel) in frames.iter().zip(ACCELS).skip(1) {
        let what = format!("{name} {accel:?}");
        let mut identical = 0;
        for (i, (got, want)) in primary_hits(frame).iter().zip(&grid_hits).enumerate() {
            let ray = pixel_test_ray(&projection, near_clip, i);
            if let Err(e) = check_hit(&set, &ray, got, want) {
                panic!("{what}: pixel {i} against the grids' frame: {e}");
            }
            if bit_exact_adapter() && got.triangle == want.triangle {
                assert_eq!(hit_bits(got), hit_bits(want), "{what}: pixel {i}");
            }
            if hit_bits(got) == hit_bits(want)
                && mask_of(frame, i, lights) == mask_of(grids, i, lights)
            {
                identical += 1;
                assert_eq!(
                    frame.rgba8[4 * i..4 * i + 4],
                    grids.rgba8[4 * i..4 * i + 4],
                    "{what}: pixel {i}: same hit and mask, other colour"
                );
                assert_eq!(frame.linear[i], grids.linear[i], "{what}: pixel {i}");
            }
        }
        // Ties may differ, but they are rare: the comparison of colours covers the image.
        assert!(
            identical * 100 >= 98 * grid_hits.len(),
            "{what}: only {identical} of {} pixels identical to the grids' frame",
            grid_hits.len()
        );
    }
    frames
}

#[test]
fn the_builtin_scene_mid_fracture_matches_with_every_accelerator() {
    let frames = check_accels("builtin", &Scene::builtin(), 3.5, true);
    for (frame, counts) in &frames {
        assert!(
            counts.lit > 500 && counts.shadowed > 50,
            "{:?}",
            frame.stats
        );
    }
    let uniform = &frames[1].0.stats;
    assert!(
        uniform.uniform_grid_pairs >= uniform.triangles,
        "{uniform:?}"
    );
    assert!(uniform.uniform_grid_cells > 0, "{uniform:?}");
    assert_eq!(frames[2].0.stats.uniform_grid_pairs, 0);
}

#[test]
fn shadows_of_single_and_double_sided_occluders_and_a_spot_match_with_every_accelerator() {
    // Two single-sided quads facing opposite ways along z and a double-sided one above a
    // single-sided floor, lit from both sides: a single-sided quad occludes only the light on
    // its front, and the camera sees one of them from behind, through it.
    let body = "[camera]\neye = [0, 3, 6]\ntarget = [0, 0.6, 0]\nfov_degrees = 60\n\
        [[materials]]\nname = \"two\"\ndouble_sided = true\n\
        [[materials]]\nname = \"one\"\ndouble_sided = false\n\
        [[objects]]\nplane = { size = [8, 8], subdivisions = 4 }\nmaterial = \"one\"\n\
        [[objects]]\nbox = { size = [0.8, 0.8, 0.8] }\ntranslate = [1.6, 0.4, 0.8]\nmaterial = \"one\"\n\
        [[objects]]\nplane = { size = [1.6, 1.6] }\nrotate = [90, 0, 0]\ntranslate = [-1, 1.2, 0]\nmaterial = \"one\"\n\
        [[objects]]\nplane = { size = [1.6, 1.6] }\nrotate = [90, 0, 0]\ntranslate = [1, 1.2, -1]\nmaterial = \"two\"\n\
        [[objects]]\nplane = { size = [1.2, 1.2] }\nrotate = [-90, 0, 0]\ntranslate = [0.3, 0.9, 1.8]\nmaterial = \"one\"\n\
        [[lights]]\nkind = \"point\"\nposition = [0.2, 2.2, -3]\nintensity = 10\n\
        [[lights]]\nkind = \"point\"\nposition = [-0.2, 2.2, 3]\nintensity = 10\n\
        [[lights]]\nkind = \"spot\"\nposition = [0.5, 4, 1]\ndirection = [-0.3, -1, -0.2]\n\
        intensity = 30\nouter_cone_degrees = 25\ninner_cone_degrees = 15\n";
    let frames = check_accels("sided", &load("sided", body), 0.0, false);
    for (frame, counts) in &frames {
        assert!(
            counts.lit > 1000 && counts.shadowed > 200,
            "{:?}",
            frame.stats
        );
    }
}

#[test]
fn frames_are_bit_identical_across_runs_for_every_accelerator() {
    let scene = Scene::builtin();
    for accel in [Accel::Uniform, Accel::Bvh] {
        let mut renderer = Renderer::new(gpu(), options(accel)).unwrap();
        let a = renderer.render(&scene, 2.0).unwrap();
        let b = renderer.render(&scene, 2.0).unwrap();
        let c = render(&scene, 2.0, accel);
        for other in [&b, &c] {
            assert_eq!(a.rgba8, other.rgba8, "{accel:?}");
            assert_eq!(
                primary_hits(&a).iter().map(hit_bits).collect::<Vec<_>>(),
                primary_hits(other).iter().map(hit_bits).collect::<Vec<_>>(),
                "{accel:?}"
            );
            assert_eq!(a.aovs.light_mask, other.aovs.light_mask, "{accel:?}");
        }
    }
}

/// `count` thin triangles of `radius` fanned around the point (0, 1, 0), all crossing it,
/// above a floor a hundred units wide: the few cells around the point hold every fan
/// triangle, so a walk through them needs more than the first rounds; long ones (radius 4)
/// span more cells than the grid's first candidates per triangle.
fn hedgehog(count: usize, radius: f32) -> String {
    let mut obj =
        String::from("v -50 0 -50\nv 50 0 -50\nv 50 0 50\nv -50 0 50\nf 1 3 2\nf 1 4 3\n");
    for i in 0..count {
        let a = i as f32 * std::f32::consts::PI / count as f32;
        let (s, c) = a.sin_cos();
        let z = 0.2 * (i as f32 / count as f32 - 0.5);
        obj += &format!(
            "v {} {} {z}\nv {} {} {z}\nv {} {} {}\n",
            radius * c,
            1.0 + radius * s,
            -radius * c,
            1.0 - radius * s,
            0.01 * s,
            1.0 - 0.01 * c,
            z + 0.01,
        );
        let v = 5 + 3 * i;
        obj += &format!("f {v} {} {}\n", v + 1, v + 2);
    }
    obj
}

fn hedgehog_scene(radius: f32) -> Scene {
    let dir = ScratchDir::new("accel-hedgehog");
    let obj = temp_file(
        &dir,
        &format!("hedgehog_{radius}.obj"),
        &hedgehog(20_000, radius),
    );
    let toml = format!(
        "[camera]\neye = [0.3, 1.2, 4]\ntarget = [0, 1, 0]\nfov_degrees = 40\n\
         [[objects]]\nmesh = {:?}\n\
         [[lights]]\nkind = \"point\"\nposition = [2, 4, 3]\nintensity = 10\n",
        obj.to_str().unwrap()
    );
    let scene = load_in(&dir, &format!("hedgehog_{radius}"), &toml);
    assert_eq!(scene.triangle_count(), 20_002);
    scene
}

#[test]
fn long_walks_redo_the_frame_with_the_same_result() {
    let scene = hedgehog_scene(0.5);
    // The walks through the fan's cells (20000 tests each) outlast the first rounds.
    let mut renderer = Renderer::new(gpu(), options(Accel::Uniform)).unwrap();
    let first = renderer.render(&scene, 0.0).unwrap();
    assert!(first.stats.redone >= 1, "{:?}", first.stats);
    let again = renderer.render(&scene, 0.0).unwrap();
    assert_eq!(again.stats.redone, 0, "more rounds, for good");
    assert_eq!(first.rgba8, again.rgba8);
    let frames = check_accels("hedgehog", &scene, 0.0, false);
    assert_eq!(frames[1].0.rgba8, first.rgba8);
    assert!(
        first
            .aovs
            .prim
            .iter()
            .filter(|&&p| p >= 2 && p != u32::MAX)
            .count()
            > 200,
        "the fan fills part of the view"
    );
}

#[test]
fn an_overflowing_uniform_grid_grows_and_redoes_the_frame_with_the_grids_hits() {
    let scene = hedgehog_scene(4.0);
    // The grid's first candidates (eight a triangle) overflow, then the walks' rounds.
    let mut renderer = Renderer::new(gpu(), options(Accel::Uniform)).unwrap();
    let first = renderer.render(&scene, 0.0).unwrap();
    assert!(first.stats.redone >= 2, "{:?}", first.stats);
    assert!(
        first.stats.uniform_grid_pairs > 8 * first.stats.triangles,
        "{:?}",
        first.stats
    );
    let again = renderer.render(&scene, 0.0).unwrap();
    assert_eq!(again.stats.redone, 0, "grown once, for good");
    assert_eq!(first.rgba8, again.rgba8);
    // Every accelerator against the CPU BVH and the grids' frame; the LBVH's walks through
    // nearly every box use full rounds (tests/lbvh_gpu.rs's hedgehog).
    let frames = check_accels("long hedgehog", &scene, 0.0, false);
    assert_eq!(frames[1].0.rgba8, first.rgba8);
}

#[test]
fn the_command_line_selects_the_accelerator_and_reports_it() {
    let dir = ScratchDir::new("accel-cli");
    let mut images = Vec::new();
    for accel in ["grids", "uniform", "bvh"] {
        let out = dir.join(format!("{accel}.png"));
        let stats = dir.join(format!("{accel}.jsonl"));
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_gridrt"))
            .args(["render", "--frames", "1..2", "--size", "40x24", "--quiet"])
            .args(["--accel", accel, "--out", out.to_str().unwrap()])
            .args(["--stats", stats.to_str().unwrap()])
            .status()
            .unwrap();
        assert!(status.success(), "--accel {accel}");
        let line: serde_json::Value =
            serde_json::from_str(std::fs::read_to_string(&stats).unwrap().trim()).unwrap();
        assert_eq!(line["options"]["accel"], accel);
        assert_eq!(line["stats"]["accel"], accel);
        images.push(std::fs::read(&out).unwrap());
    }
    // The built-in scene's frame has no ties at this size: the same image every way.
    assert!(images.iter().all(|image| image == &images[0]));
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_gridrt"))
        .args(["render", "--accel", "kd-tree", "--dry-run"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(
        message.contains("--accel") && message.contains("uniform"),
        "{message}"
    );
}
