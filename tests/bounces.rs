//! Secondary rays in the renderer: every pixel's first secondary ray (the bounce1 AOV)
//! against the CPU BVH's trace of the reflection rebuilt from the GPU's primary hit (a mirror
//! scene and the built-in scene), refraction through a glass sphere against the closed form,
//! total internal reflection, determinism, the overflow-and-redo path and `--bounces`.

mod common;

use common::hits::check_hit;
use common::{gpu, ScratchDir};
use glam::{DVec3, Vec3};
use gridrt::internals::camera_grid::Projection;
use gridrt::internals::reference::{Bvh, TriangleSet};
use gridrt::internals::secondary::DEFAULT_IVW_ROUNDS;
use gridrt::render::{Frame, RenderOptions, Renderer};
use gridrt::scene::Scene;
use gridrt::trace::Secondary;

fn options(size: u32, bounces: u32) -> RenderOptions {
    RenderOptions {
        width: size,
        height: size,
        bounces,
        ..Default::default()
    }
}

fn toml_scene(name: &str, body: &str) -> Scene {
    let dir = ScratchDir::new("bounces");
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, body).unwrap();
    Scene::load(&path).unwrap()
}

/// A mirror floor under three coloured objects, seen at a slant.
fn mirror_scene() -> Scene {
    toml_scene(
        "mirror",
        r#"
[camera]
eye = [0, 3, 6]
target = [0, 0, 0]
fov_degrees = 50

[[materials]]
name = "mirror"
base_color = [0.1, 0.1, 0.1]
mirror = 0.9

[[materials]]
name = "red"
base_color = [0.8, 0.1, 0.1]

[[materials]]
name = "tinted mirror"
base_color = [0.2, 0.2, 0.2]
mirror = [0.9, 0.5, 0.2]

[[lights]]
kind = "point"
position = [2, 5, 3]
intensity = 40

[[objects]]
plane = { size = [8, 8], subdivisions = 4 }
material = "mirror"

[[objects]]
box = { size = [1, 1, 1] }
translate = [-1.2, 0.6, 0]
rotate = [0, 30, 0]
material = "red"

[[objects]]
sphere = { radius = 0.7, segments = 24, rings = 12 }
translate = [1.0, 0.9, -0.5]
material = "tinted mirror"

[[objects]]
box = { size = [6, 3, 0.2] }
translate = [0, 1.5, -3]
material = "red"
"#,
    )
}

/// A glass sphere of radius 1 at the origin, alone, filling most of the view.
fn glass_sphere(ior: f32) -> Scene {
    toml_scene(
        &format!("glass-{ior}"),
        &format!(
            r#"
[camera]
eye = [0, 0, 4]
target = [0, 0, 0]
fov_degrees = 32

[[materials]]
name = "glass"
transmission = 1.0
ior = {ior}

[[objects]]
sphere = {{ radius = 1, segments = 96, rings = 48 }}
material = "glass"
"#
        ),
    )
}

fn render(scene: &Scene, time: f32, options: RenderOptions) -> (Frame, Renderer<'static>) {
    let mut renderer = Renderer::new(gpu(), options).unwrap();
    let frame = renderer.render(scene, time).unwrap();
    (frame, renderer)
}

/// Checks every pixel's bounce1 AOV against the CPU BVH's trace of the first child the
/// CPU mirror spawns from the GPU's primary hit; returns the pixels with a secondary ray and
/// the frame's redos.
fn check_first_secondary_rays(name: &str, scene: &Scene, time: f32, size: u32) -> (usize, u32) {
    let (frame, _) = render(scene, time, options(size, 1));
    let triangles = scene.world_triangles(time);
    let set = TriangleSet::new(&triangles, &vec![true; triangles.len()]).unwrap();
    let bvh = Bvh::build(&set);
    let with_rays = common::bounces::check_bounce1(scene, &frame, &set, &bvh, check_hit)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    (with_rays, frame.stats.redone)
}

#[test]
fn mirror_reflections_hit_what_the_cpu_bvh_hits() {
    let (with_rays, _) = check_first_secondary_rays("mirror scene", &mirror_scene(), 0.0, 64);
    assert!(with_rays > 64 * 64 / 3, "{with_rays} pixels see a mirror");
}

#[test]
fn reflections_in_the_builtin_scene_hit_what_the_cpu_bvh_hits() {
    let (with_rays, _) = check_first_secondary_rays("built-in scene", &Scene::builtin(), 1.0, 48);
    assert!(with_rays > 100, "{with_rays} pixels see a mirror or glass");
}

#[test]
fn walks_through_a_crowded_cell_get_more_rounds_not_truncated() {
    // A wide mirror under a tiny dense sphere: the sphere's 32768 triangles share a few
    // cells of the uniform grid, so reflections passing by test more triangles than the
    // first rounds allow; the frame is redone with more rounds, and every hit is kept.
    let scene = toml_scene(
        "crowded",
        r#"
[camera]
eye = [0, 4, 0.3]
target = [0, 0, 0]
up = [0, 0, -1]
fov_degrees = 12

[[materials]]
name = "mirror"
mirror = 1.0

[[objects]]
plane = { size = [100, 100] }
material = "mirror"

[[objects]]
sphere = { radius = 0.08, segments = 128, rings = 128 }
translate = [0, 0.6, 0]
"#,
    );
    let (with_rays, redone) = check_first_secondary_rays("crowded cell", &scene, 0.0, 32);
    assert!(with_rays > 500, "{with_rays} pixels see the mirror");
    assert!(redone > 0, "walks were left over and the frame redone");
    let (_, renderer) = render(&scene, 0.0, options(32, 1));
    let rounds = renderer.bounces().unwrap().rounds();
    assert!(rounds > DEFAULT_IVW_ROUNDS, "{rounds} IVW rounds");
}

/// Fresnel reflectance of unpolarized light, in f64, from Snell's law.
fn fresnel(cos_i: f64, n1: f64, n2: f64) -> f64 {
    let sin_t = n1 / n2 * (1.0 - cos_i * cos_i).sqrt();
    let cos_t = (1.0 - sin_t * sin_t).sqrt();
    let rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    let rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t);
    0.5 * (rs * rs + rp * rp)
}

#[test]
fn refraction_through_a_glass_sphere_matches_the_closed_form() {
    let ior = 1.5f64;
    let scene = glass_sphere(ior as f32);
    let size = 48;
    let (frame, renderer) = render(&scene, 0.0, options(size, 2));
    let bounces = renderer.bounces().unwrap();
    let first = bounces.read_list(gpu(), 1).unwrap();
    let second = bounces.read_list(gpu(), 2).unwrap();
    let run = |list: &gridrt::internals::secondary::BounceList, pixel: u32| -> Vec<usize> {
        (0..list.paths.len())
            .filter(|&i| list.paths[i].pixel == pixel)
            .collect()
    };
    let camera = scene.frame_inputs(0.0).camera.with_resolution(size, size);
    let projection = camera.projection().unwrap();
    let eye = camera.eye.as_dvec3();
    let mut checked = 0;
    for pixel in 0..size * size {
        if frame.aovs.prim[pixel as usize] == u32::MAX {
            assert!(run(&first, pixel).is_empty());
            continue;
        }
        let d = projection
            .pixel_ray(pixel % size, pixel / size)
            .as_dvec3()
            .normalize();
        // Impact parameter: the ray's distance from the centre.
        let sin_i = eye.cross(d).length();
        if sin_i > 0.85 {
            continue; // near the silhouette the facets dominate
        }
        let cos_i = (1.0 - sin_i * sin_i).sqrt();
        let sin_t = sin_i / ior;
        let cos_t = (1.0 - sin_t * sin_t).sqrt();
        let f = fresnel(cos_i, 1.0, ior);
        // Bounce 1: the reflection (weight F), then the refraction (weight 1 - F), which
        // crosses the sphere along a chord of 2 cos(theta_t).
        let rays = run(&first, pixel);
        assert_eq!(rays.len(), 2, "pixel {pixel}: reflection and refraction");
        let (reflected, refracted) = (rays[0], rays[1]);
        assert!(
            (f64::from(first.paths[reflected].weight[0]) - f).abs() < 5e-3,
            "pixel {pixel}: F"
        );
        assert!((f64::from(first.paths[refracted].weight[1]) - (1.0 - f)).abs() < 5e-3);
        assert_eq!(
            first.hits[reflected].triangle,
            u32::MAX,
            "nothing else to reflect"
        );
        let chord = f64::from(first.hits[refracted].t);
        assert!(
            (chord - 2.0 * cos_t).abs() < 2e-2,
            "pixel {pixel}: chord {chord} vs {}",
            2.0 * cos_t
        );
        // Bounce 2: inside, the reflection, then the exit, deviated by 2 (theta_i - theta_t)
        // and weighted (1 - F)^2 (Fresnel is the same both ways).
        let inner = run(&second, pixel);
        assert_eq!(
            inner.len(),
            2,
            "pixel {pixel}: internal reflection and exit"
        );
        let exit = inner[1];
        let out = Vec3::from(second.rays[exit].direction).as_dvec3();
        let deviation = out.dot(d).clamp(-1.0, 1.0).acos();
        let expected = 2.0 * (sin_i.asin() - sin_t.asin());
        assert!(
            (deviation - expected).abs() < 2e-2,
            "pixel {pixel}: deviation {deviation} vs {expected}"
        );
        let weight = f64::from(second.paths[exit].weight[2]);
        assert!(
            (weight - (1.0 - f) * (1.0 - f)).abs() < 1e-2,
            "pixel {pixel}: exit weight {weight}"
        );
        let exit_point = Vec3::from(second.rays[exit].origin).as_dvec3();
        assert!(
            (exit_point.length() - 1.0).abs() < 1e-2,
            "the exit lies on the sphere"
        );
        checked += 1;
    }
    assert!(checked > 300, "{checked} pixels checked");
}

#[test]
fn total_internal_reflection_sends_everything_to_the_mirror_ray() {
    // The camera inside a glass box: walls met beyond the critical angle reflect all.
    let scene = toml_scene(
        "inside-glass",
        r#"
[camera]
eye = [0, 0, 0]
target = [0.3, 0.2, -1]
fov_degrees = 100

[[materials]]
name = "glass"
transmission = 1.0
ior = 1.5

[[objects]]
box = { size = [4, 4, 4] }
material = "glass"
"#,
    );
    let size = 40;
    let (frame, renderer) = render(&scene, 0.0, options(size, 1));
    let list = renderer.bounces().unwrap().read_list(gpu(), 1).unwrap();
    let projection = scene
        .frame_inputs(0.0)
        .camera
        .with_resolution(size, size)
        .projection()
        .unwrap();
    let critical_sin2 = 1.0 / (1.5f64 * 1.5);
    let (mut total, mut partial) = (0, 0);
    for pixel in 0..size * size {
        assert_ne!(
            frame.aovs.prim[pixel as usize],
            u32::MAX,
            "the box surrounds the camera"
        );
        let d = projection
            .pixel_ray(pixel % size, pixel / size)
            .as_dvec3()
            .normalize();
        let n = DVec3::from(frame.aovs.normal[pixel as usize].map(f64::from));
        let cos_i = -d.dot(n);
        let sin2 = 1.0 - cos_i * cos_i;
        let rays: Vec<usize> = (0..list.paths.len())
            .filter(|&i| list.paths[i].pixel == pixel)
            .collect();
        if (sin2 - critical_sin2).abs() < 1e-3 {
            continue;
        }
        if sin2 > critical_sin2 {
            assert_eq!(rays.len(), 1, "pixel {pixel}: total internal reflection");
            assert_eq!(list.paths[rays[0]].weight, [1.0; 3]);
            let r = Vec3::from(list.rays[rays[0]].direction).as_dvec3();
            assert!(
                (r - (d + 2.0 * cos_i * n)).length() < 1e-5,
                "pixel {pixel}: mirror direction"
            );
            total += 1;
        } else {
            assert_eq!(rays.len(), 2, "pixel {pixel}: reflection and refraction");
            partial += 1;
        }
    }
    assert!(
        total > 50 && partial > 50,
        "{total} totally reflected, {partial} not"
    );
}

/// Asserts bit-identical images and AOVs, naming the first differing pixel.
fn assert_same_frame(a: &Frame, b: &Frame) {
    let first = |what: &str, x: Vec<u64>, y: Vec<u64>| {
        assert_eq!(x.len(), y.len(), "{what}: lengths");
        if let Some(i) = (0..x.len()).find(|&i| x[i] != y[i]) {
            panic!("{what} differs first at {i}: {:x} vs {:x}", x[i], y[i]);
        }
    };
    let bits = |v: &[f32]| v.iter().map(|f| u64::from(f.to_bits())).collect::<Vec<_>>();
    let words = |v: &[u32]| v.iter().map(|&w| u64::from(w)).collect::<Vec<_>>();
    first(
        "rgba8",
        a.rgba8.iter().map(|&b| u64::from(b)).collect(),
        b.rgba8.iter().map(|&b| u64::from(b)).collect(),
    );
    first(
        "radiance",
        bits(&a.linear.concat()),
        bits(&b.linear.concat()),
    );
    first("prim", words(&a.aovs.prim), words(&b.aovs.prim));
    first("depth", bits(&a.aovs.depth), bits(&b.aovs.depth));
    first(
        "normal",
        bits(&a.aovs.normal.concat()),
        bits(&b.aovs.normal.concat()),
    );
    first(
        "bounce1 prim",
        words(&a.aovs.bounce1_prim),
        words(&b.aovs.bounce1_prim),
    );
    first(
        "bounce1 depth",
        bits(&a.aovs.bounce1_depth),
        bits(&b.aovs.bounce1_depth),
    );
    first("shadow", words(&a.aovs.shadow), words(&b.aovs.shadow));
    assert!(a.aovs == b.aovs, "other AOVs differ");
}

#[test]
fn frames_with_bounces_are_deterministic_and_redo_after_overflow() {
    // Glass fills most of the view: the first bounce needs about two rays a pixel, more
    // than the lists first hold, so the first frame grows and is redone.
    let scene = glass_sphere(1.5);
    let mut a = Renderer::new(gpu(), options(40, 3)).unwrap();
    let first = a.render(&scene, 0.0).unwrap();
    assert!(
        first.stats.redone > 0,
        "the first frame overflowed and was redone"
    );
    let again = a.render(&scene, 0.0).unwrap();
    assert_eq!(again.stats.redone, 0);
    assert_same_frame(&first, &again);
    let pixels = 40 * 40;
    assert_eq!(first.stats.bounce_rays.len(), 3);
    assert!(first.stats.bounce_rays[0] > pixels as u32);
    // A second renderer, after another scene left stale data behind, gives the same bits.
    let mut b = Renderer::new(gpu(), options(40, 3)).unwrap();
    b.render(&mirror_scene(), 0.0).unwrap();
    let other = b.render(&scene, 0.0).unwrap();
    assert_same_frame(&first, &other);
    let builtin = |secondary| {
        let mut r = Renderer::new(
            gpu(),
            RenderOptions {
                secondary,
                ..options(48, 2)
            },
        )
        .unwrap();
        r.render(&Scene::builtin(), 1.5).unwrap()
    };
    let ivw = builtin(Secondary::Ivw);
    assert_eq!(ivw.stats.secondary.as_deref(), Some("ivw"));
    let ec = builtin(Secondary::Ec);
    assert_eq!(ec.stats.secondary.as_deref(), Some("ec"));
    assert_eq!(ivw.rgba8, builtin(Secondary::Ivw).rgba8, "IVW twice");
    // EC and IVW agree hit for hit up to ties, so the images agree but for a few pixels.
    let differing = ivw
        .rgba8
        .chunks_exact(4)
        .zip(ec.rgba8.chunks_exact(4))
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 2))
        .count();
    assert!(
        differing <= 48 * 48 / 100,
        "{differing} pixels differ between IVW and EC"
    );
}

#[test]
fn bounces_zero_traces_no_secondary_rays_and_more_than_eight_is_an_error() {
    let (frame, renderer) = render(&mirror_scene(), 0.0, options(32, 0));
    assert!(renderer.bounces().is_none());
    assert!(frame.aovs.bounce1_prim.is_empty() && frame.stats.bounce_rays.is_empty());
    assert!(renderer
        .passes()
        .iter()
        .all(|p| !p.name.starts_with("bounce") && !p.name.starts_with("uniform")));
    let with = render(&mirror_scene(), 0.0, options(32, 1)).0;
    assert_eq!(
        frame.aovs.prim, with.aovs.prim,
        "the primary hits do not change"
    );
    assert_ne!(frame.rgba8, with.rgba8, "the mirror shows the reflections");
    let Err(e) = Renderer::new(gpu(), options(8, 9)) else {
        panic!("9 bounces accepted");
    };
    assert!(e.to_string().contains("at most 8"), "{e}");
}

/// A diffuse plane under a light; `unused_mirror` adds a mirror material no triangle uses,
/// so the scene may spawn secondary rays (its bounces are traced) though no hit does.
fn diffuse_scene(unused_mirror: bool) -> Scene {
    let mirror = if unused_mirror {
        "[[materials]]\nname = \"unused mirror\"\nmirror = 0.9\n"
    } else {
        ""
    };
    toml_scene(
        &format!("diffuse{}", u8::from(unused_mirror)),
        &format!(
            r#"
[camera]
eye = [0, 3, 6]
target = [0, 0, 0]
fov_degrees = 50

{mirror}
[[lights]]
kind = "point"
position = [2, 5, 3]
intensity = 40

[[objects]]
plane = {{ size = [8, 8], subdivisions = 4 }}
"#
        ),
    )
}

#[test]
fn a_renderer_keeps_no_secondary_rays_of_its_previous_frame() {
    // Found by tests/fuzz_frames.rs: a bounce's list was emptied by the dispatch over its
    // parents, which runs no workgroup when there are none, so after the mirror scene's two
    // bounces a scene without mirrors shaded the mirror scene's second-bounce rays again.
    // (A scene with no mirror material at all traces no bounces: the unused one keeps them.)
    let diffuse = diffuse_scene(true);
    for secondary in [Secondary::Ivw, Secondary::Ec] {
        let options = RenderOptions {
            secondary,
            ..options(32, 2)
        };
        let mut renderer = Renderer::new(gpu(), options.clone()).unwrap();
        let mirrored = renderer.render(&mirror_scene(), 0.0).unwrap();
        assert!(
            mirrored.stats.bounce_rays[1] > 0,
            "{secondary:?}: the mirror scene has second bounces: {:?}",
            mirrored.stats.bounce_rays
        );
        let used = renderer.render(&diffuse, 0.0).unwrap();
        let fresh = Renderer::new(gpu(), options)
            .unwrap()
            .render(&diffuse, 0.0)
            .unwrap();
        assert_eq!(used.stats.bounce_rays, [0, 0], "{secondary:?}");
        let bits =
            |f: &Frame| -> Vec<u32> { f.linear.iter().flatten().map(|x| x.to_bits()).collect() };
        let differing = bits(&used)
            .iter()
            .zip(bits(&fresh))
            .position(|(a, b)| *a != b);
        assert_eq!(
            differing, None,
            "{secondary:?}: first radiance word differing"
        );
        assert!(used.rgba8 == fresh.rgba8, "{secondary:?}: image");
    }
}

#[test]
fn tiled_frames_with_bounces_equal_the_untiled_frame_the_first_time() {
    // Found by tests/fuzz_frames.rs: the tile after one whose bounce lists overflowed was
    // submitted with the old capacity; it overflowed too, but needed no more than the grown
    // capacity, so it was kept without its secondary rays instead of being redone.
    let scene = glass_sphere(1.5);
    let whole = render(&scene, 0.0, options(32, 2)).0;
    for max_tile_pixels in [64, 128, 256] {
        let tiled = render(
            &scene,
            0.0,
            RenderOptions {
                max_tile_pixels: Some(max_tile_pixels),
                ..options(32, 2)
            },
        )
        .0;
        assert_eq!(
            tiled.stats.bounce_rays, whole.stats.bounce_rays,
            "tiles of {max_tile_pixels} pixels: rays per bounce"
        );
        let bits =
            |f: &Frame| -> Vec<u32> { f.linear.iter().flatten().map(|x| x.to_bits()).collect() };
        let differing = bits(&tiled)
            .iter()
            .zip(bits(&whole))
            .position(|(a, b)| *a != b);
        assert_eq!(
            differing, None,
            "tiles of {max_tile_pixels} pixels: first radiance word differing"
        );
    }
}

#[test]
fn an_opaque_scene_skips_its_bounces_and_renders_what_traced_bounces_render() {
    // No material mirrors or transmits: the frame graph leaves out the uniform grid and the
    // bounces, and the frame equals, bit for bit, the frame of the same geometry with an
    // unused mirror material, whose bounces are traced and spawn nothing; also after a
    // mirror scene left rays, counters and a bounce1 AOV behind in the renderer.
    let (opaque, traced) = (diffuse_scene(false), diffuse_scene(true));
    assert!(!opaque
        .materials
        .iter()
        .any(gridrt::scene::Material::spawns_secondary_rays));
    for secondary in [Secondary::Ivw, Secondary::Ec] {
        let options = RenderOptions {
            secondary,
            ..options(32, 2)
        };
        let mut renderer = Renderer::new(gpu(), options.clone()).unwrap();
        let names =
            |r: &Renderer| -> Vec<String> { r.passes().iter().map(|p| p.name.clone()).collect() };
        let with_bounces = renderer.render(&traced, 0.0).unwrap();
        assert!(names(&renderer).contains(&"bounce trace 2".to_string()));
        renderer.render(&mirror_scene(), 0.0).unwrap();
        let skipped = renderer.render(&opaque, 0.0).unwrap();
        let passes = names(&renderer);
        assert!(
            passes
                .iter()
                .all(|p| !p.starts_with("uniform grid") && !p.starts_with("bounce")),
            "{secondary:?}: {passes:?}"
        );
        assert_eq!(skipped.stats.bounce_rays, [0, 0], "{secondary:?}");
        assert_eq!(skipped.stats.redone, 0, "{secondary:?}");
        let first_rays = &skipped.aovs.bounce1_prim;
        assert!(first_rays.len() == 32 * 32 && first_rays.iter().all(|&t| t == u32::MAX));
        assert_same_frame(&with_bounces, &skipped);
    }
}
