//! A scene past one storage binding on the real device: a 3.38M-triangle heightfield whose
//! corners (162 MB) and rest vertices (136 MB) exceed lavapipe's 128 MiB binding, rendered
//! small and checked against the CPU BVH on a sample of pixels, then traced by the `Tracer`.
//! Heavy (3.4 GiB, under a minute on two cores), hence ignored:
//! `cargo test --release --test scene_scale -- --ignored --nocapture`
//! (`GRIDRT_SCALE_QUADS=N`: N x N quads instead; 1448 is about the most lavapipe holds, 4.19M
//! triangles, where the 32-byte per-triangle buffers fill one binding).

mod common;

use std::time::Instant;

use common::gpu;
use common::hits::{check_pixel, pixel_test_ray};
use glam::Vec3;
use gridrt::internals::reference::{Bvh, RayHit, TriangleSet};
use gridrt::render::{RenderOptions, Renderer};
use gridrt::scene::{Camera, Light, LightKind, Material, MeshInput, Scene, SceneInput};
use gridrt::trace::{Ray, Tracer, TracerOptions};

/// Quads a side by default: 2 * 1300² = 3,380,000 triangles on 1301² = 1,692,601 vertices.
const QUADS: u32 = 1300;

fn quads() -> u32 {
    std::env::var("GRIDRT_SCALE_QUADS")
        .ok()
        .map(|n| {
            n.parse()
                .expect("GRIDRT_SCALE_QUADS: a number of quads a side")
        })
        .unwrap_or(QUADS)
}
const SIZE: u32 = 96;

/// `n` x `n` quads over [-1, 1]², rippled so neighbours are not coplanar.
fn heightfield(n: u32) -> MeshInput {
    let mut positions = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (
                -1.0 + 2.0 * i as f32 / n as f32,
                -1.0 + 2.0 * j as f32 / n as f32,
            );
            positions.push([x, y, 0.05 * (17.0 * x).sin() * (13.0 * y).cos()]);
        }
    }
    let mut indices = Vec::with_capacity(2 * (n * n) as usize);
    for j in 0..n {
        for i in 0..n {
            let v = j * (n + 1) + i;
            indices.push([v, v + 1, v + n + 2]);
            indices.push([v, v + n + 2, v + n + 1]);
        }
    }
    MeshInput::new("heightfield", positions, indices)
}

fn scene() -> Scene {
    SceneInput::new()
        .mesh(heightfield(quads()))
        .material(Material::diffuse("white", [0.8, 0.8, 0.8]))
        .camera(Camera {
            eye: Vec3::new(0.0, -2.2, 2.2),
            target: Vec3::ZERO,
            up: Vec3::Z,
            fov_y_degrees: 45.0,
            width: SIZE,
            height: SIZE,
        })
        .light(Light {
            name: "key".into(),
            kind: LightKind::Point,
            position: Vec3::new(1.0, -1.0, 3.0),
            direction: Vec3::NEG_Z,
            color: [1.0; 3],
            intensity: 20.0,
            range: None,
        })
        .build()
        .unwrap()
}

#[test]
#[ignore = "3.38M triangles: cargo test --release --test scene_scale -- --ignored --nocapture"]
fn a_scene_past_one_binding_renders_and_traces_like_the_cpu_reference() {
    let scene = scene();
    let geometry = scene.geometry_at(0.0);
    let binding = gpu().max_storage_binding();
    assert!(
        48 * geometry.triangles.len() as u64 > binding,
        "corners must split"
    );
    assert!(
        80 * geometry.vertices.len() as u64 > binding,
        "rest vertices must split"
    );
    let triangles = scene.world_triangles(0.0);
    let double_sided = scene.materials[0].double_sided;
    let set = TriangleSet::new(&triangles, &vec![double_sided; triangles.len()]).unwrap();
    let bvh = Bvh::build(&set);
    // The triangles past the first corner window are the heightfield's far rows.
    let beyond_first = (binding / 48) as u32;

    let options = RenderOptions {
        width: SIZE,
        height: SIZE,
        bounces: 0,
        ..Default::default()
    };
    let mut renderer = Renderer::new(gpu(), options.clone()).unwrap();
    let started = Instant::now();
    renderer.render(&scene, 0.0).unwrap();
    let first = started.elapsed();
    let started = Instant::now();
    let frame = renderer.render(&scene, 0.0).unwrap();
    println!(
        "{} triangles, {} vertices at {SIZE}x{SIZE}: first frame {:.2} s, next {:.2} s ({})",
        geometry.triangles.len(),
        geometry.vertices.len(),
        first.as_secs_f64(),
        started.elapsed().as_secs_f64(),
        gpu().describe()
    );
    assert!(frame
        .aovs
        .prim
        .iter()
        .any(|&p| p != u32::MAX && p >= beyond_first));
    let camera = scene.frame_inputs(0.0).camera.with_resolution(SIZE, SIZE);
    let projection = camera.projection().unwrap();
    // Every seventh pixel (all rows and columns are sampled).
    for i in (0..(SIZE * SIZE) as usize).step_by(7) {
        let ray = pixel_test_ray(&projection, options.grid.near_clip, i);
        let want = bvh.closest_hit(ray.origin, ray.dir, ray.t_min, ray.t_max, ray.cull);
        if let Err(e) = check_pixel(&set, &ray, frame.aovs.prim[i], frame.aovs.depth[i], &want) {
            panic!("pixel {i}: {e}");
        }
    }

    let mut tracer = Tracer::new(gpu(), TracerOptions::default()).unwrap();
    tracer.load_scene(&scene, 0.0).unwrap();
    let mut rng = common::rng(3);
    let rays: Vec<Ray> = (0..4096)
        .map(|_| {
            use rand::Rng;
            let target = [
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                0.0,
            ];
            let origin = [
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.5..1.5),
                1.0,
            ];
            Ray {
                origin,
                t_min: 0.0,
                direction: [target[0] - origin[0], target[1] - origin[1], -1.0],
                t_max: f32::INFINITY,
            }
        })
        .collect();
    let hits = tracer.closest_hits(&rays).unwrap();
    assert!(hits
        .iter()
        .any(|h| h.triangle != u32::MAX && h.triangle >= beyond_first));
    let test_ray = |r: &Ray| common::hits::TestRay {
        origin: Vec3::from_array(r.origin),
        dir: Vec3::from_array(r.direction),
        t_min: r.t_min,
        t_max: r.t_max,
        cull: gridrt::internals::reference::CullMode::None,
    };
    let want: Vec<RayHit> = rays
        .iter()
        .map(|r| {
            let r = test_ray(r);
            bvh.closest_hit(r.origin, r.dir, r.t_min, r.t_max, r.cull)
        })
        .collect();
    common::hits::assert_hits_agree("tracer", &set, |i| test_ray(&rays[i]), &hits, &want);
}
