//! Whole frames of the built-in scene: determinism, a stored snapshot, and the CLI.
//!
//! The snapshot `tests/snapshots/builtin_128_t1.png` is the built-in scene at t = 1 s,
//! 128x128, default options but no bounces: on a bit-exact adapter a frame with `bounces = 0`
//! must equal it bit for bit (the image of the renderer before secondary rays). Regenerate it after an intended change to the image with
//! `GRIDRT_UPDATE_SNAPSHOTS=1 cargo test --release --test render` and look at the new file
//! before committing it.

mod common;

use std::path::PathBuf;
use std::process::Command;

use common::{gpu, ScratchDir};
use gridrt::render::{Readback, RenderOptions, Renderer, SliceSpacing};
use gridrt::scene::Scene;

fn options(size: u32) -> RenderOptions {
    RenderOptions {
        width: size,
        height: size,
        ..Default::default()
    }
}

#[test]
fn two_renders_of_a_frame_are_bit_identical() {
    let scene = Scene::builtin();
    let mut a = Renderer::new(gpu(), options(96)).unwrap();
    let mut b = Renderer::new(gpu(), options(96)).unwrap();
    // Renderer `a` renders another frame first, so reused buffers hold stale data.
    a.render(&scene, 4.0).unwrap();
    let first = a.render(&scene, 3.5).unwrap();
    let second = b.render(&scene, 3.5).unwrap();
    assert_eq!(first.rgba8, second.rgba8, "image");
    assert_eq!(first.aovs, second.aovs, "AOVs");
    assert!(
        first.aovs.prim.iter().any(|&p| p != u32::MAX),
        "the camera sees geometry"
    );
}

/// A frame that reads back only the image skips the radiance and the shading normals (unless
/// it bounces, which adds to the radiance); a later frame that reads them back writes them.
#[test]
fn frames_write_the_radiance_and_normals_they_read_back() {
    let scene = Scene::builtin();
    for bounces in [0, 1] {
        let reference = Renderer::new(
            gpu(),
            RenderOptions {
                bounces,
                ..options(64)
            },
        )
        .unwrap()
        .render(&scene, 2.0)
        .unwrap();
        let mut renderer = Renderer::new(
            gpu(),
            RenderOptions {
                bounces,
                ..options(64)
            },
        )
        .unwrap();
        renderer.set_readback(Readback {
            image: true,
            ..Readback::NONE
        });
        let image_only = renderer.render(&scene, 2.0).unwrap();
        assert_eq!(
            image_only.rgba8, reference.rgba8,
            "{bounces} bounces: image"
        );
        assert!(image_only.linear.is_empty() && image_only.aovs.normal.is_empty());
        renderer.set_readback(Readback::ALL);
        let everything = renderer.render(&scene, 2.0).unwrap();
        assert_eq!(
            everything.linear, reference.linear,
            "{bounces} bounces: radiance"
        );
        assert_eq!(everything.aovs, reference.aovs, "{bounces} bounces: AOVs");
    }
}

#[test]
fn builtin_scene_matches_its_snapshot() {
    let scene = Scene::builtin();
    let no_bounces = RenderOptions {
        bounces: 0,
        ..options(128)
    };
    let frame = Renderer::new(gpu(), no_bounces)
        .unwrap()
        .render(&scene, 1.0)
        .unwrap();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots/builtin_128_t1.png");
    if std::env::var_os("GRIDRT_UPDATE_SNAPSHOTS").is_some() {
        gridrt::export::write_png(&path, &frame).unwrap();
        eprintln!("updated {}", path.display());
        return;
    }
    let reference = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (see this file's docs to regenerate)",
                path.display()
            )
        })
        .to_rgba8();
    assert_eq!(reference.dimensions(), (128, 128));
    if common::hits::bit_exact_adapter() {
        assert!(
            reference.as_raw() == &frame.rgba8,
            "bounces 0 differs from {} on a bit-exact adapter",
            path.display()
        );
    }
    // Tolerance: drivers may round transcendental functions differently, so a channel may
    // differ by a few levels; more than 0.5% of pixels differing by more than 8 is a change.
    let differing = reference
        .as_raw()
        .chunks_exact(4)
        .zip(frame.rgba8.chunks_exact(4))
        .filter(|(r, f)| r.iter().zip(f.iter()).any(|(a, b)| a.abs_diff(*b) > 8))
        .count();
    assert!(
        differing <= 128 * 128 / 200,
        "{differing} pixels differ from {} by more than 8 levels",
        path.display()
    );
}

#[test]
fn primary_hits_match_the_cpu_reference_tracer() {
    for spacing in [SliceSpacing::Uniform, SliceSpacing::Adaptive] {
        primary_hits_match_the_cpu_reference_tracer_with(spacing);
    }
}

fn primary_hits_match_the_cpu_reference_tracer_with(spacing: SliceSpacing) {
    use common::hits::{check_pixel, pixel_test_ray};
    use gridrt::internals::reference::Bvh;
    let scene = Scene::builtin();
    let size = 64;
    // Mid-fracture: flying fragments make the grid work hardest.
    let time = 3.5;
    let mut spaced = options(size);
    spaced.grid.spacing = spacing;
    let frame = Renderer::new(gpu(), spaced)
        .unwrap()
        .render(&scene, time)
        .unwrap();
    // The CPU side deforms on the CPU, so corners can differ in the last bit from the GPU's;
    // hits on either side of a shared edge may then go either way (a tie).
    let set = common::hits::scene_triangle_set(&scene, time).unwrap();
    let bvh = Bvh::build(&set);
    let camera = scene.frame_inputs(time).camera.with_resolution(size, size);
    let projection = camera.projection().unwrap();
    let near_clip = options(size).grid.near_clip;
    for y in 0..size {
        for x in 0..size {
            let i = (y * size + x) as usize;
            let ray = pixel_test_ray(&projection, near_clip, i);
            let want = bvh.closest_hit(ray.origin, ray.dir, ray.t_min, ray.t_max, ray.cull);
            let (prim, depth) = (frame.aovs.prim[i], frame.aovs.depth[i]);
            if let Err(e) = check_pixel(&set, &ray, prim, depth, &want) {
                panic!("{spacing:?}: pixel {x},{y}: {e}");
            }
        }
    }
}

/// Asserts that a tiled frame equals the untiled one: bit for bit on a bit-exact adapter
/// (all but `heat`, which counts the tests of each tile's own grid), elsewhere every hit by
/// the hit rule (`common::hits`).
fn assert_tiled_frame_equals(
    what: &str,
    scene: &Scene,
    options: &RenderOptions,
    tiled: &gridrt::render::Frame,
    whole: &gridrt::render::Frame,
) {
    use common::hits::{bit_exact_adapter, check_hit, pixel_test_ray};
    use gridrt::internals::reference::RayHit;
    assert_eq!((tiled.width, tiled.height), (whole.width, whole.height));
    let (a, b) = (&tiled.aovs, &whole.aovs);
    assert_eq!(a.heat.len(), b.heat.len(), "{what}: heat pixels");
    assert_eq!(
        a.bounce1_prim.len(),
        b.bounce1_prim.len(),
        "{what}: bounce1 pixels"
    );
    if bit_exact_adapter() {
        let bits = |v: &[[f32; 4]]| v.iter().flatten().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert!(tiled.rgba8 == whole.rgba8, "{what}: image");
        assert!(
            bits(&tiled.linear) == bits(&whole.linear),
            "{what}: radiance"
        );
        let depth = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert!(depth(&a.depth) == depth(&b.depth), "{what}: depth");
        assert!(a.prim == b.prim, "{what}: triangles");
        assert!(a.normal == b.normal, "{what}: normals");
        assert!(a.barycentric == b.barycentric, "{what}: barycentrics");
        assert!(a.light_mask == b.light_mask, "{what}: shadow mask");
        assert!(a.shadow == b.shadow, "{what}: shadow");
        assert!(a.bounce1_prim == b.bounce1_prim, "{what}: bounce1.prim");
        let bounce_depth = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert!(
            bounce_depth(&a.bounce1_depth) == bounce_depth(&b.bounce1_depth),
            "{what}: bounce1.depth"
        );
        return;
    }
    let set = common::hits::scene_triangle_set(scene, tiled.stats.time).unwrap();
    let camera = options
        .camera
        .unwrap_or(scene.frame_inputs(tiled.stats.time).camera)
        .with_resolution(options.width, options.height);
    let projection = camera.projection().unwrap();
    let hit = |aovs: &gridrt::render::Aovs, i: usize| RayHit {
        t: aovs.depth[i],
        triangle: aovs.prim[i],
        u: aovs.barycentric[i][0],
        v: aovs.barycentric[i][1],
    };
    for i in 0..a.prim.len() {
        let ray = pixel_test_ray(&projection, options.grid.near_clip, i);
        if let Err(e) = check_hit(&set, &ray, &hit(a, i), &hit(b, i)) {
            panic!("{what}: pixel {i}: {e}");
        }
    }
}

#[test]
fn tiled_frames_equal_the_untiled_frame() {
    let scene = Scene::builtin();
    // 75x53 in tiles of at most 700 pixels: edge tiles reach past the image on both sides.
    let whole_options = RenderOptions {
        width: 75,
        height: 53,
        ..Default::default()
    };
    let tiled_options = RenderOptions {
        max_tile_pixels: Some(700),
        ..whole_options.clone()
    };
    let mut whole = Renderer::new(gpu(), whole_options.clone()).unwrap();
    let mut tiled = Renderer::new(gpu(), tiled_options).unwrap();
    assert_eq!(whole.tile_count(), 1);
    assert!(tiled.tile_count() >= 6, "{} tiles", tiled.tile_count());
    // Mid-fracture (fragments everywhere) and two frames in flight at once.
    let (first, second) = (
        tiled.submit(&scene, 3.5).unwrap(),
        tiled.submit(&scene, 1.0).unwrap(),
    );
    let first = tiled.finish(&scene, first).unwrap();
    let second = tiled.finish(&scene, second).unwrap();
    for (time, frame) in [(3.5, first), (1.0, second)] {
        let reference = whole.render(&scene, time).unwrap();
        assert!(reference.aovs.prim.iter().any(|&p| p != u32::MAX));
        assert!(
            reference.aovs.shadow.iter().any(|&s| s > 0),
            "lights see the scene"
        );
        let what = format!("t = {time}");
        assert_tiled_frame_equals(&what, &scene, &whole_options, &frame, &reference);
        assert_eq!(frame.stats.triangles, reference.stats.triangles);
        // Edge tiles' pixels past the image cast shadow rays too.
        let rays =
            |f: &gridrt::render::Frame| f.stats.lights.iter().map(|l| l.shadow_rays).sum::<u32>();
        assert!(rays(&frame) >= rays(&reference), "{what}: shadow rays");
    }
    let error = tiled
        .outputs()
        .err()
        .expect("tiled frames have no GPU outputs");
    assert!(
        matches!(error, gridrt::GpuError::TiledFrame { .. }),
        "{error}"
    );
}

/// The object-space accelerators render tiled frames too: each tile's primary rays come from
/// its sub-window of the one camera, and the frame equals the untiled one.
#[test]
fn tiled_frames_equal_the_untiled_frame_under_every_accel() {
    use gridrt::render::Accel;
    let scene = Scene::builtin();
    for accel in [Accel::Uniform, Accel::Bvh] {
        let whole_options = RenderOptions {
            width: 48,
            height: 40,
            accel,
            ..Default::default()
        };
        let mut tiled = Renderer::new(
            gpu(),
            RenderOptions {
                max_tile_pixels: Some(600),
                ..whole_options.clone()
            },
        )
        .unwrap();
        assert!(tiled.tile_count() >= 3, "{} tiles", tiled.tile_count());
        let frame = tiled.render(&scene, 3.5).unwrap();
        let reference = Renderer::new(gpu(), whole_options.clone())
            .unwrap()
            .render(&scene, 3.5)
            .unwrap();
        assert_eq!(frame.stats.accel, accel);
        assert!(reference.aovs.prim.iter().any(|&p| p != u32::MAX));
        assert_tiled_frame_equals(
            &format!("{accel:?}"),
            &scene,
            &whole_options,
            &frame,
            &reference,
        );
    }
}

fn gridrt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gridrt"))
}

fn temp_dir(name: &str) -> ScratchDir {
    ScratchDir::new(&format!("cli-{name}"))
}

#[test]
fn render_command_exercises_every_flag() {
    let dir = temp_dir("flags");
    let out = dir.join("f_####.exr");
    let stats = dir.join("stats.jsonl");
    let status = gridrt()
        .args([
            "render", "--frames", "2..=3", "--size", "48x32", "--aov", "--quiet",
        ])
        .args([
            "--out",
            out.to_str().unwrap(),
            "--stats",
            stats.to_str().unwrap(),
        ])
        .args([
            "--eye", "0,2,6", "--target", "0,1,0", "--up", "0,1,0", "--fov", "50",
        ])
        .args(["--light-scale", "2", "--exposure", "0.8"])
        .args(["--point-light", "-1,4,2", "--point-light", "2,3,-1,40"])
        .args([
            "--tile-size",
            "16",
            "--slices",
            "8",
            "--slice-spacing",
            "geometric",
            "--tiles-per-group",
            "1",
            "--near-clip",
            "0.01",
        ])
        .status()
        .unwrap();
    assert!(status.success());
    for name in [
        "f_0002.exr",
        "f_0003.exr",
        "f_0002_aov.exr",
        "f_0003_aov.exr",
    ] {
        assert!(dir.join(name).is_file(), "{name} written");
    }
    assert!(
        !dir.join("f_0004.exr").exists(),
        "..= is inclusive, no more"
    );
    let aov = exr::prelude::read_all_data_from_file(dir.join("f_0002_aov.exr")).unwrap();
    let mut layers: Vec<String> = aov
        .layer_data
        .iter()
        .map(|l| {
            l.attributes
                .layer_name
                .as_ref()
                .map(|n| n.to_string())
                .unwrap_or_default()
        })
        .collect();
    layers.sort();
    assert_eq!(
        layers,
        [
            "bounce1.depth",
            "bounce1.prim",
            "depth",
            "heat",
            "normal",
            "prim",
            "shadow"
        ]
    );
    assert!(aov
        .layer_data
        .iter()
        .all(|l| l.size.0 == 48 && l.size.1 == 32));
    // JSON Lines: one object per frame.
    let text = std::fs::read_to_string(&stats).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|line| serde_json::from_str(line).unwrap())
        .collect();
    assert_eq!(lines.len(), 2);
    assert!(!lines[0]["stats"]["pass_ms"].as_array().unwrap().is_empty());
    // One bounce by default, its tracer chosen per adapter and reported.
    assert_eq!(lines[0]["options"]["bounces"], 1);
    assert_eq!(lines[0]["options"]["secondary"], "auto");
    assert_eq!(lines[0]["options"]["slice_spacing"], "geometric");
    assert!((lines[0]["options"]["near_clip"].as_f64().unwrap() - 0.01).abs() < 1e-6);
    assert_eq!(lines[0]["stats"]["secondary"], "ivw");
    assert!(lines[0]["stats"]["bounce_rays"][0].as_u64().unwrap() > 0);
    // The built-in scene has its own lights; the two named ones are added to them.
    let lights = lines[0]["stats"]["lights"].as_array().unwrap();
    let scene_lights = gridrt::scene::Scene::builtin().light_count();
    assert_eq!(lights.len(), scene_lights + 2);
    assert!(lights[0]["shadow_rays"].as_u64().unwrap() > 0);
    assert!(lights[0]["chunks"].as_u64().unwrap() > 0);

    let png = dir.join("one.png");
    let status = gridrt()
        .args([
            "render", "--frames", "0..1", "--size", "16x16", "--quiet", "--out",
        ])
        .arg(&png)
        .status()
        .unwrap();
    assert!(status.success());
    assert_eq!(image::open(&png).unwrap().to_rgba8().dimensions(), (16, 16));
}

#[test]
fn info_describes_a_scene_file() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/obj/shapes.obj");
    let output = gridrt().args(["info", scene]).output().unwrap();
    assert!(output.status.success());
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(text.contains("triangles"), "{text}");
}

#[test]
fn bad_arguments_get_clear_messages() {
    let cases: &[(&[&str], &str)] = &[
        (&["render", "--size", "12"], "WxH"),
        (&["render", "--size", "0x4"], "1 to 16384"),
        (&["render", "--frames", "5..2"], "selects no frame"),
        (&["render", "--frames", "x"], "A..B"),
        (&["render", "--out", "a.jpg"], ".png or .exr"),
        (&["render", "--frames", "0..2", "--out", "same.png"], "####"),
        (&["render", "--eye", "1,2"], "x,y,z"),
        (&["render", "missing.obj"], "missing.obj"),
        (&["render", "--bounces", "9"], "0..=8"),
        (&["render", "--secondary", "bvh"], "ivw"),
    ];
    for (args, expected) in cases {
        let output = gridrt().args(*args).output().unwrap();
        assert!(!output.status.success(), "{args:?} must fail");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}
