//! A program whose own simulation moves the triangles: a cloth (a 24 x 24 mass-spring grid,
//! Verlet-integrated on the CPU) falls onto a spinning cube. Each frame hands gridrt the new
//! vertex positions ([`Scene::set_mesh_positions`]) and the cube's transform
//! ([`Scene::set_mesh_transform`]); the renderer uploads just those, never the topology.
//!
//! `cargo run --release --example cloth -- [OUT_DIR] [FRAMES]` (default out/cloth, 48 frames)

use std::error::Error;
use std::path::PathBuf;

use glam::{Quat, Vec3};
use gridrt::render::{RenderOptions, Renderer};
use gridrt::scene::{Camera, Material, MeshInput, MeshTransform, Scene, SceneInput};
use gridrt::Gpu;

const N: usize = 24;
const SPACING: f32 = 2.0 / (N - 1) as f32;

/// The cloth's particles: current and previous positions (Verlet).
struct Cloth {
    position: Vec<Vec3>,
    previous: Vec<Vec3>,
}

impl Cloth {
    fn new() -> Cloth {
        let position: Vec<Vec3> = (0..N * N)
            .map(|k| {
                let (i, j) = ((k % N) as f32, (k / N) as f32);
                Vec3::new(-1.0 + i * SPACING, 1.6, -1.0 + j * SPACING)
            })
            .collect();
        Cloth {
            previous: position.clone(),
            position,
        }
    }

    fn triangles() -> Vec<[u32; 3]> {
        let mut triangles = Vec::new();
        for j in 0..N - 1 {
            for i in 0..N - 1 {
                let v = (j * N + i) as u32;
                let n = N as u32;
                triangles.push([v, v + n, v + 1]);
                triangles.push([v + 1, v + n, v + n + 1]);
            }
        }
        triangles
    }

    /// One step: gravity, then distance constraints to grid neighbours, then a collision
    /// with the cube of half-size `half` centred at the origin.
    fn step(&mut self, dt: f32, half: f32) {
        for (p, q) in self.position.iter_mut().zip(self.previous.iter_mut()) {
            let velocity = (*p - *q) * 0.99;
            *q = *p;
            *p += velocity + Vec3::new(0.0, -9.8, 0.0) * dt * dt;
        }
        for _ in 0..8 {
            for k in 0..N * N {
                let (i, j) = (k % N, k / N);
                for other in [(i + 1 < N).then(|| k + 1), (j + 1 < N).then(|| k + N)]
                    .into_iter()
                    .flatten()
                {
                    let delta = self.position[other] - self.position[k];
                    let length = delta.length().max(1e-6);
                    let correction = delta * (0.5 * (length - SPACING) / length);
                    self.position[k] += correction;
                    self.position[other] -= correction;
                }
            }
            // A particle inside the (slightly padded) cube leaves it by the nearest face and
            // loses its velocity, as friction would.
            let padded = half + 0.02;
            for (p, q) in self.position.iter_mut().zip(self.previous.iter_mut()) {
                let depth = Vec3::splat(padded) - p.abs();
                if depth.min_element() <= 0.0 {
                    continue;
                }
                let axis = if depth.x < depth.y.min(depth.z) {
                    0
                } else if depth.y < depth.z {
                    1
                } else {
                    2
                };
                p[axis] = padded.copysign(p[axis]);
                *q = *p;
            }
        }
    }

    fn positions(&self) -> Vec<[f32; 3]> {
        self.position.iter().map(|p| p.to_array()).collect()
    }
}

fn cube(half: f32) -> MeshInput {
    let corners: Vec<[f32; 3]> = (0..8)
        .map(|k| {
            let s = |bit: usize| if k & bit != 0 { half } else { -half };
            [s(1), s(2), s(4)]
        })
        .collect();
    let faces = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let indices = faces
        .iter()
        .flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]])
        .collect();
    MeshInput {
        material: 1,
        ..MeshInput::new("cube", corners, indices)
    }
}

fn main() -> Result<(), Box<dyn Error>> {
    let mut args = std::env::args().skip(1);
    let out_dir = PathBuf::from(args.next().unwrap_or_else(|| "out/cloth".into()));
    let frames: usize = args.next().map_or(Ok(48), |n| n.parse())?;
    std::fs::create_dir_all(&out_dir)?;

    let half = 0.5;
    let mut cloth = Cloth::new();
    let mut scene: Scene = SceneInput::new()
        .mesh(MeshInput::new(
            "cloth",
            cloth.positions(),
            Cloth::triangles(),
        ))
        .mesh(cube(half))
        .material(Material {
            double_sided: true,
            ..Material::diffuse("cloth", [0.8, 0.2, 0.2])
        })
        .material(Material::diffuse("cube", [0.7, 0.7, 0.75]))
        .camera(Camera {
            eye: Vec3::new(2.8, 2.4, 3.6),
            target: Vec3::new(0.0, 0.3, 0.0),
            up: Vec3::Y,
            fov_y_degrees: 45.0,
            width: 256,
            height: 192,
        })
        .build()?;

    let gpu = Gpu::new()?;
    println!("{}", gpu.describe());
    let mut renderer = Renderer::new(
        &gpu,
        RenderOptions {
            width: 256,
            height: 192,
            ..Default::default()
        },
    )?;
    let dt = 1.0 / 60.0;
    for frame_number in 0..frames {
        for _ in 0..2 {
            cloth.step(dt, half);
        }
        scene.set_mesh_positions(0, &cloth.positions(), None)?;
        let angle = frame_number as f32 * 0.03;
        scene.set_mesh_transform(
            1,
            MeshTransform {
                rotation: Quat::from_rotation_y(angle),
                ..Default::default()
            },
        )?;
        let frame = renderer.render(&scene, 0.0)?;
        let path = out_dir.join(format!("cloth_{frame_number:03}.png"));
        gridrt::export::write_png(&path, &frame)?;
        println!(
            "{}: {:.1} ms, {} of {} triangles binned",
            path.display(),
            frame.stats.wall_ms,
            frame.stats.binned_triangles,
            frame.stats.triangles
        );
    }
    Ok(())
}
