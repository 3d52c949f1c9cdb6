//! The shading pass against closed-form radiance (a Lambertian plane under a point light and
//! under a spotlight), with primary hits from the CPU reference tracer.

mod common;

use common::{gpu, ScratchDir};
use glam::Vec3;
use gridrt::internals::camera_grid::gpu::GpuProjection;
use gridrt::internals::frame_setup::FrameSetup;
use gridrt::internals::reference::{Bvh, CullMode, RayHit, TriangleSet};
use gridrt::render::{Shading, ShadingOptions, LIGHT_TABLE_CAPACITY};
use gridrt::scene::Scene;

const SIZE: u32 = 48;

fn plane_scene(light: &str) -> Scene {
    scene_with("plane = { size = [20, 20], subdivisions = 3 }", light)
}

/// The plane scene with `object` (a TOML shape or mesh) in place of the plane.
fn scene_with(object: &str, light: &str) -> Scene {
    let toml = format!(
        r#"
[camera]
eye = [0, 6, 0]
target = [0, 0, 0]
up = [0, 0, -1]
fov_degrees = 60
width = {SIZE}
height = {SIZE}

[[materials]]
name = "matte"
base_color = [0.5, 0.25, 0.75]

[[lights]]
{light}

[[objects]]
name = "floor"
{object}
material = "matte"
"#
    );
    let dir = ScratchDir::new("shading");
    let path = dir.join(format!("plane-{}-{}.toml", light.len(), object.len()));
    std::fs::write(&path, toml).unwrap();
    Scene::load(&path).unwrap()
}

/// What the shading test compares, per pixel.
struct Shaded {
    /// GPU linear radiance.
    radiance: Vec<[f32; 4]>,
    /// GPU tonemapped sRGB, packed RGBA8.
    rgba8: Vec<u32>,
    /// The CPU reference hit that was shaded.
    hits: Vec<RayHit>,
    /// The pixel's ray (origin, unit direction).
    rays: Vec<(Vec3, Vec3)>,
}

/// Shades the CPU reference's primary hits of `scene`, or only misses when `all_miss`.
fn shade(scene: &Scene, all_miss: bool) -> Shaded {
    let gpu = gpu();
    let inputs = scene.frame_inputs(0.0);
    let camera = inputs.camera.with_resolution(SIZE, SIZE);
    let triangles = scene.world_triangles(0.0);
    let set = TriangleSet::new(&triangles, &vec![true; triangles.len()]).unwrap();
    let bvh = Bvh::build(&set);
    let mut rays = Vec::new();
    let hits: Vec<RayHit> = (0..SIZE * SIZE)
        .map(|i| {
            let (o, d) = camera.ray(i % SIZE, i / SIZE);
            rays.push((o, d));
            if all_miss {
                RayHit::MISS
            } else {
                bvh.closest_hit(o, d, 0.0, f32::INFINITY, CullMode::None)
            }
        })
        .collect();
    let mut setup = FrameSetup::new(gpu).unwrap();
    setup
        .upload_geometry(gpu, &scene.geometry, &scene.materials)
        .unwrap();
    setup.upload_frame(gpu, &inputs).unwrap();
    let mut shading = Shading::new(gpu, SIZE, SIZE).unwrap();
    shading.upload_materials(gpu, &scene.materials).unwrap();
    let options = ShadingOptions {
        ambient: [0.0; 3],
        ..Default::default()
    };
    let projection = GpuProjection::Pinhole(camera.projection().unwrap());
    shading
        .upload_frame(gpu, &projection.uniform(), &inputs.lights, &options, &setup)
        .unwrap();
    let hit_buffer = gpu
        .upload("hits", &hits, wgpu::BufferUsages::empty())
        .unwrap();
    // Every light sees every point: the closed forms have no shadows.
    let words = inputs.lights.len().div_ceil(32).max(1) * (SIZE * SIZE) as usize;
    let all_lit = gpu
        .upload(
            "shadow mask",
            &vec![u32::MAX; words],
            wgpu::BufferUsages::empty(),
        )
        .unwrap();
    let mut encoder = gpu.encoder("shade");
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        setup.record(gpu, &mut pass).unwrap();
        shading
            .record(gpu, &mut pass, &hit_buffer, &all_lit, &setup, None)
            .unwrap();
    }
    gpu.submit_and_wait(encoder).unwrap();
    let radiance = gpu
        .read_buffer(shading.radiance(), (SIZE * SIZE) as usize)
        .unwrap();
    let rgba8 = gpu
        .read_buffer(shading.rgba8(), (SIZE * SIZE) as usize)
        .unwrap();
    Shaded {
        radiance,
        rgba8,
        hits,
        rays,
    }
}

fn check_against(scene: &Scene, closed_form: impl Fn(Vec3) -> Vec3) {
    let Shaded {
        radiance,
        hits,
        rays,
        ..
    } = shade(scene, false);
    let mut lit = 0;
    for (i, hit) in hits.iter().enumerate() {
        assert!(hit.is_hit(), "pixel {i} sees the plane");
        let (o, d) = rays[i];
        let point = o + hit.t * d;
        let want = closed_form(point);
        let got = Vec3::from_slice(&radiance[i][..3]);
        assert!(
            (got - want).abs().max_element() <= 2e-3 * (1.0 + want.max_element()),
            "pixel {i} at {point}: GPU {got}, closed form {want}"
        );
        lit += usize::from(want.max_element() > 0.0);
    }
    assert!(lit > 0, "some pixels are lit");
}

#[test]
fn lambertian_plane_under_a_point_light() {
    let height = 2.0;
    let intensity = 10.0;
    let scene = plane_scene(&format!(
        r#"name = "bulb"
kind = "point"
position = [0.5, {height}, -0.25]
intensity = {intensity}"#
    ));
    let albedo = Vec3::new(0.5, 0.25, 0.75);
    check_against(&scene, |p| {
        let to_light = Vec3::new(0.5, height, -0.25) - p;
        let d = to_light.length();
        // L = albedo/pi * I * cos(theta) / d^2 with cos(theta) = height / d.
        albedo / std::f32::consts::PI * intensity * (height / d) / (d * d)
    });
}

/// The plane under `count` point lights in a row: the shading kernel reads up to
/// `LIGHT_TABLE_CAPACITY` lights from its uniform table (one pipeline per count) and more from
/// the storage buffer, so this checks each count of the table and the loop beyond it.
fn check_point_lights(count: usize) {
    let position = |i: usize| Vec3::new(i as f32 - 2.0, 1.5 + 0.25 * i as f32, -0.5);
    let intensity = |i: usize| 2.0 + i as f32;
    let lights: Vec<String> = (0..count)
        .map(|i| {
            let p = position(i);
            format!(
                "name = \"bulb {i}\"\nkind = \"point\"\nposition = [{}, {}, {}]\nintensity = {}",
                p.x,
                p.y,
                p.z,
                intensity(i)
            )
        })
        .collect();
    let scene = plane_scene(&lights.join("\n\n[[lights]]\n"));
    assert_eq!(scene.light_count(), count);
    let albedo = Vec3::new(0.5, 0.25, 0.75);
    check_against(&scene, |p| {
        (0..count)
            .map(|i| {
                let to_light = position(i) - p;
                let d = to_light.length();
                albedo / std::f32::consts::PI * intensity(i) * (to_light.y / d) / (d * d)
            })
            .sum()
    });
}

#[test]
fn lambertian_plane_under_each_count_of_table_lights_and_beyond() {
    assert_eq!(LIGHT_TABLE_CAPACITY, 4);
    for count in 2..=LIGHT_TABLE_CAPACITY + 1 {
        check_point_lights(count);
    }
}

/// The plane as an OBJ quad whose vertices have `normal` (none when `None`), under a point
/// light at (0.5, 2, -0.25): the kernel skips the vertex normals when the scene has none, and
/// must not when it has, so the tilted normal has to light the quad.
fn check_obj_quad(normal: Option<Vec3>) {
    let dir = ScratchDir::new("shading");
    let mut obj = String::from("v -10 0 -10\nv -10 0 10\nv 10 0 10\nv 10 0 -10\n");
    let faces = match normal {
        Some(n) => {
            obj += &format!("vn {} {} {}\n", n.x, n.y, n.z);
            "f 1//1 2//1 3//1\nf 1//1 3//1 4//1\n"
        }
        None => "f 1 2 3\nf 1 3 4\n",
    };
    obj += faces;
    let obj_path = dir.join(format!("quad-{}.obj", normal.is_some()));
    std::fs::write(&obj_path, obj).unwrap();
    let scene = scene_with(
        &format!("mesh = {:?}", obj_path.to_str().unwrap()),
        r#"name = "bulb"
kind = "point"
position = [0.5, 2, -0.25]
intensity = 10"#,
    );
    let albedo = Vec3::new(0.5, 0.25, 0.75);
    let shading_normal = normal.unwrap_or(Vec3::Y).normalize();
    check_against(&scene, |p| {
        let to_light = Vec3::new(0.5, 2.0, -0.25) - p;
        let d = to_light.length();
        let cosine = shading_normal.dot(to_light / d).max(0.0);
        albedo / std::f32::consts::PI * 10.0 * cosine / (d * d)
    });
}

#[test]
fn obj_quad_without_normals_is_lit_by_its_geometric_normal() {
    check_obj_quad(None);
}

#[test]
fn obj_quad_with_tilted_normals_is_lit_by_them() {
    check_obj_quad(Some(Vec3::new(0.5, 1.0, 0.0)));
}

#[test]
fn lambertian_plane_under_a_spotlight() {
    let scene = plane_scene(
        r#"name = "spot"
kind = "spot"
position = [0, 3, 0]
direction = [0, -1, 0]
intensity = 20
inner_cone_degrees = 10
outer_cone_degrees = 30"#,
    );
    let albedo = Vec3::new(0.5, 0.25, 0.75);
    let (inner, outer) = (10f32.to_radians().cos(), 30f32.to_radians().cos());
    check_against(&scene, |p| {
        let to_light = Vec3::new(0.0, 3.0, 0.0) - p;
        let d = to_light.length();
        let cos_theta = 3.0 / d;
        // glTF KHR_lights_punctual smooth cone: the angle to the axis is theta itself.
        let cone = ((cos_theta - outer) / (inner - outer)).clamp(0.0, 1.0);
        albedo / std::f32::consts::PI * 20.0 * cos_theta * cone * cone / (d * d)
    });
}

#[test]
fn misses_show_the_tonemapped_background() {
    let scene = plane_scene(
        r#"name = "bulb"
kind = "point"
position = [0, 2, 0]
intensity = 1"#,
    );
    let shaded = shade(&scene, true);
    let background = ShadingOptions::default().background;
    // Narkowicz's ACES fit, then the sRGB transfer function, then 8-bit rounding.
    let encode = |x: f32| {
        let mapped = ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0);
        let srgb = if mapped <= 0.0031308 {
            12.92 * mapped
        } else {
            1.055 * mapped.powf(1.0 / 2.4) - 0.055
        };
        (srgb * 255.0 + 0.5).floor() as u32
    };
    let want = encode(background[0])
        | encode(background[1]) << 8
        | encode(background[2]) << 16
        | 255 << 24;
    for (i, (radiance, rgba)) in shaded.radiance.iter().zip(&shaded.rgba8).enumerate() {
        assert_eq!(&radiance[..3], &background, "pixel {i} radiance");
        let got = rgba.to_le_bytes();
        let expected = want.to_le_bytes();
        for c in 0..4 {
            assert!(
                got[c].abs_diff(expected[c]) <= 1,
                "pixel {i}: {got:?} vs {expected:?}"
            );
        }
    }
}
