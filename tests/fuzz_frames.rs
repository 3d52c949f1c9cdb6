//! Differential fuzzing of whole frames and ray batches against the CPU BVH
//! (`gridrt::internals::reference`), on random scenes, views and options.
//!
//! A frame case is a random scene (triangle soups, meshes with shared edges and vertices,
//! closed boxes the camera may sit in, zero-area, collinear and sliver triangles, coplanar
//! overlapping copies, scales from 1e-3 to 1e3 and offsets up to 1e6, single- and
//! double-sided, mirror and glass materials, long needles and thin strips across the view,
//! 0..3 point or spot lights outside, inside or on the geometry), a random camera (outside,
//! inside, along an axis, grazing a triangle, on an edge's line looking along it, in a
//! triangle's plane, near the origin with the geometry up to 1e6 away, facing away from
//! everything;
//! fields of view from 0.5 to 179 degrees; sizes such as 1x1, 1xN, 17x5) and random
//! options (tile size, slices, spacing, k, trace variant, accelerator, bounces 0..2,
//! IVW or EC). It is rendered twice by one renderer and once by a fresh one, and:
//! - the frames are bit-identical (determinism, and nothing read from stale buffers);
//! - every pixel's primary hit agrees with the CPU BVH under `common::hits::check_hit`;
//! - every pixel's and light's shadow bit agrees with `reference::shadow`, or is a tie
//!   verified in f64 (`common::shadows::is_tie`, `reach_tie`);
//! - with bounces, every pixel's bounce1 AOV agrees with the CPU BVH's trace of the first
//!   secondary ray the CPU mirror spawns from the GPU's primary hit.
//!
//! A trace case is a random triangle soup and a random ray batch for `Tracer` (IVW or EC,
//! culling on or off): origins inside and outside, axis-parallel, tiny and huge directions,
//! empty, inverted and infinite `[t_min, t_max]`; hits must agree with the CPU BVH, any-hit
//! flags with its any-hit, and batches holding a NaN, an infinite origin or direction or a
//! zero or subnormal direction must be refused with a typed error naming the first bad ray.
//!
//! `cargo test` runs [`SHORT_FRAMES`] frame cases and [`SHORT_TRACES`] trace cases (seed 1).
//! A long run:
//!
//! ```text
//! GRIDRT_FUZZ_EXECS=2000 nice -n 10 cargo test --release --test fuzz_frames -- \
//!     --ignored --nocapture
//! ```
//!
//! `GRIDRT_FUZZ_SEED` picks another seed, `GRIDRT_FUZZ_CASE=N` replays case N alone. A
//! failing case prints its seed, number and description and is written to
//! `target/fuzz-failures/frames-<seed>-<case>.txt`; minimised cases are kept as the
//! regression tests at the end of this file.

mod common;

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use common::hits::{check_hit, pixel_test_ray, TestRay};
use common::shadows::{is_tie, reach_tie};
use common::{gpu, ScratchDir};
use glam::{Quat, Vec3};
use gridrt::internals::camera_grid::gpu::{trace_loop_bound, LOOP_ITERATION_LIMIT};
use gridrt::internals::camera_grid::{Projection, SliceSpacing, TraceVariant};
use gridrt::internals::reference::shadow::{light_visible, shadow_ray};
use gridrt::internals::reference::{Bvh, CullMode, RayHit, TriangleSet};
use gridrt::internals::uniform_grid::Ray;
use gridrt::render::{Accel, Frame, RenderOptions, Renderer};
use gridrt::scene::{Camera, GpuLight, Light, LightKind, Material, MeshInput, Scene, SceneInput};
use gridrt::trace::{Secondary, Tracer, TracerOptions};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Frame cases of the default run (each renders [`SCENES_PER_CASE`] scenes and one twice more).
const SHORT_FRAMES: u64 = 6;
/// Trace cases of the default run.
const SHORT_TRACES: u64 = 12;

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|s| s.parse().ok())
}

fn seed() -> u64 {
    env_u64("GRIDRT_FUZZ_SEED").unwrap_or(1)
}

/// The cases to run: `GRIDRT_FUZZ_CASE` alone, else `0..execs`.
fn cases(execs: u64) -> std::ops::Range<u64> {
    match env_u64("GRIDRT_FUZZ_CASE") {
        Some(case) => case..case + 1,
        None => 0..execs,
    }
}

fn case_rng(seed: u64, case: u64, stream: u64) -> StdRng {
    StdRng::seed_from_u64(
        seed.wrapping_mul(0x9e37_79b9_7f4a_7c15)
            ^ case.wrapping_mul(0xbf58_476d_1ce4_e5b9)
            ^ stream,
    )
}

/// Writes a failing case's description and reason to `target/fuzz-failures/` and panics
/// with both.
fn fail(kind: &str, seed: u64, case: u64, description: &str, reason: &str) -> ! {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz-failures");
    let path = dir.join(format!("{kind}-{seed}-{case}.txt"));
    let text = format!(
        "GRIDRT_FUZZ_SEED={seed} GRIDRT_FUZZ_CASE={case} cargo test --release --test fuzz_frames\n\
         {reason}\n\n{description}"
    );
    let written = std::fs::create_dir_all(&dir)
        .and_then(|_| std::fs::write(&path, &text))
        .map(|_| path.display().to_string())
        .unwrap_or_else(|e| format!("(not written: {e})"));
    panic!("{kind} case failed, seed {seed} case {case} ({written}):\n{reason}\n{description}");
}

// ---------------------------------------------------------------------------------------
// Random scenes.

/// A mesh with shared vertices: positions, triangles, a material per triangle.
type SharedMesh = (Vec<Vec3>, Vec<[u32; 3]>, Vec<u32>);

/// A random scene as plain data, so a failing case can be printed and minimised.
#[derive(Clone, Debug)]
struct SceneSpec {
    /// World-space corners of every triangle, and its material.
    triangles: Vec<([Vec3; 3], u32)>,
    /// Shared-vertex meshes: positions, indices, materials.
    meshes: Vec<SharedMesh>,
    materials: Vec<Material>,
    lights: Vec<Light>,
    camera: Camera,
}

impl SceneSpec {
    fn build(&self) -> Result<Scene, String> {
        let mut input = SceneInput::new();
        if !self.triangles.is_empty() {
            let positions = self
                .triangles
                .iter()
                .flat_map(|(c, _)| c.map(|p| p.to_array()))
                .collect();
            let indices = (0..self.triangles.len() as u32)
                .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
                .collect();
            let mut mesh = MeshInput::new("soup", positions, indices);
            mesh.triangle_materials = Some(self.triangles.iter().map(|t| t.1).collect());
            input = input.mesh(mesh);
        }
        for (i, (positions, indices, materials)) in self.meshes.iter().enumerate() {
            let mut mesh = MeshInput::new(
                format!("mesh{i}"),
                positions.iter().map(|p| p.to_array()).collect(),
                indices.clone(),
            );
            mesh.triangle_materials = Some(materials.clone());
            input = input.mesh(mesh);
        }
        for m in &self.materials {
            input = input.material(m.clone());
        }
        for l in &self.lights {
            input = input.light(l.clone());
        }
        input
            .camera(self.camera)
            .build()
            .map_err(|e| format!("scene input refused: {e}"))
    }

    fn all_corners(&self) -> Vec<Vec3> {
        let mut points: Vec<Vec3> = self.triangles.iter().flat_map(|t| t.0).collect();
        for (positions, _, _) in &self.meshes {
            points.extend(positions);
        }
        points
    }

    fn describe(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "camera: {:?}", self.camera);
        for (i, m) in self.materials.iter().enumerate() {
            let _ = writeln!(
                s,
                "material {i}: double_sided {} mirror {:?} transmission {} ior {}",
                m.double_sided, m.mirror, m.transmission, m.ior
            );
        }
        for l in &self.lights {
            let _ = writeln!(
                s,
                "light: {:?} at {:?} dir {:?} intensity {} range {:?}",
                l.kind, l.position, l.direction, l.intensity, l.range
            );
        }
        let _ = writeln!(s, "soup ({} triangles):", self.triangles.len());
        for (c, m) in &self.triangles {
            let _ = writeln!(s, "  {:?} {:?} {:?} material {m}", c[0], c[1], c[2]);
        }
        for (positions, indices, materials) in &self.meshes {
            let _ = writeln!(
                s,
                "mesh: positions {positions:?}\n  indices {indices:?}\n  materials {materials:?}"
            );
        }
        s
    }
}

fn unit_vector(r: &mut StdRng) -> Vec3 {
    loop {
        let v = Vec3::new(
            r.random_range(-1.0..=1.0),
            r.random_range(-1.0..=1.0),
            r.random_range(-1.0..=1.0),
        );
        let l = v.length();
        if l > 0.1 && l <= 1.0 {
            return v / l;
        }
    }
}

fn axis(r: &mut StdRng) -> Vec3 {
    let a = [Vec3::X, Vec3::Y, Vec3::Z][r.random_range(0..3)];
    if r.random_bool(0.5) {
        a
    } else {
        -a
    }
}

fn random_point(r: &mut StdRng, extent: f32) -> Vec3 {
    Vec3::new(
        r.random_range(-extent..=extent),
        r.random_range(-extent..=extent),
        r.random_range(-extent..=extent),
    )
}

fn random_material(r: &mut StdRng, i: usize) -> Material {
    let mut m = Material::diffuse(
        format!("m{i}"),
        [r.random(), r.random(), r.random()].map(|c: f32| 0.1 + 0.9 * c),
    );
    m.double_sided = r.random_bool(0.5);
    if r.random_bool(0.3) {
        let k = r.random_range(0.2..=1.0);
        m.mirror = [k, k * r.random::<f32>(), k];
    }
    if r.random_bool(0.2) {
        m.transmission = r.random_range(0.3..=1.0);
        m.ior = r.random_range(1.0..=2.0);
    }
    m
}

/// Unit-scale triangles of the chosen kinds, before the case's scale and offset.
fn random_geometry(r: &mut StdRng, materials: u32, spec: &mut SceneSpec) {
    let material = |r: &mut StdRng| r.random_range(0..materials);
    let parts = r.random_range(1..=4);
    for _ in 0..parts {
        match r.random_range(0..8) {
            // Long needles and thin strips across the whole scene: one triangle over many
            // tiles, cells and slices.
            7 => {
                for _ in 0..r.random_range(1..=6) {
                    let a = random_point(r, 1.0);
                    let b = -a + random_point(r, 0.2);
                    let width = 10f32.powf(r.random_range(-6.0..=-1.0));
                    let m = a.lerp(b, r.random_range(0.0..=1.0f32));
                    let tri = [a, b, m + unit_vector(r) * width];
                    spec.triangles.push((tri, material(r)));
                }
            }
            // A dense cluster: thousands of small triangles in a few cells, past the grids'
            // first capacities (the frame is redone after they grow).
            6 if r.random_bool(0.3) => {
                let c = random_point(r, 0.5);
                let spread = r.random_range(0.05..=0.5);
                for _ in 0..r.random_range(2000..=6000) {
                    let p = c + random_point(r, spread);
                    let tri = [p, p + random_point(r, 0.05), p + random_point(r, 0.05)];
                    spec.triangles.push((tri, material(r)));
                }
            }
            // Axis-aligned quads on a lattice: edges and corners shared, rays along axes
            // and through edges exactly.
            6 => {
                let n = r.random_range(1..=4);
                let a = r.random_range(0..3);
                let (b, c) = ((a + 1) % 3, (a + 2) % 3);
                let level = [0.0, 0.5, -0.25][r.random_range(0..3)];
                for i in 0..n {
                    for j in 0..n {
                        let corner = |di: usize, dj: usize| {
                            let mut p = Vec3::splat(level);
                            p[b] = -1.0 + 2.0 * (i + di) as f32 / n as f32;
                            p[c] = -1.0 + 2.0 * (j + dj) as f32 / n as f32;
                            p
                        };
                        let m = material(r);
                        spec.triangles
                            .push(([corner(0, 0), corner(1, 0), corner(1, 1)], m));
                        spec.triangles
                            .push(([corner(0, 0), corner(1, 1), corner(0, 1)], m));
                    }
                }
            }
            // A soup.
            0 => {
                let size = r.random_range(0.05..=1.5);
                for _ in 0..r.random_range(1..=30) {
                    let c = random_point(r, 1.0);
                    let tri = [0; 3].map(|_| c + random_point(r, size));
                    spec.triangles.push((tri, material(r)));
                }
            }
            // A height field with shared vertices (watertight edges), randomly oriented.
            1 => {
                let (nx, ny) = (r.random_range(1..=7u32), r.random_range(1..=7u32));
                let rotation = Quat::from_axis_angle(unit_vector(r), r.random_range(0.0..6.3));
                let flat = r.random_bool(0.3);
                let centre = random_point(r, 0.5);
                let mut positions = Vec::new();
                for j in 0..=ny {
                    for i in 0..=nx {
                        let h = if flat {
                            0.0
                        } else {
                            r.random_range(-0.3..=0.3)
                        };
                        let p = Vec3::new(
                            2.0 * i as f32 / nx as f32 - 1.0,
                            h,
                            2.0 * j as f32 / ny as f32 - 1.0,
                        );
                        positions.push(centre + rotation * p);
                    }
                }
                let mut indices = Vec::new();
                for j in 0..ny {
                    for i in 0..nx {
                        let a = j * (nx + 1) + i;
                        let (b, c, d) = (a + 1, a + nx + 1, a + nx + 2);
                        if r.random_bool(0.5) {
                            indices.push([a, c, b]);
                            indices.push([b, c, d]);
                        } else {
                            indices.push([a, c, d]);
                            indices.push([a, d, b]);
                        }
                    }
                }
                let one = material(r);
                let materials = indices
                    .iter()
                    .map(|_| if r.random_bool(0.8) { one } else { material(r) })
                    .collect();
                spec.meshes.push((positions, indices, materials));
            }
            // A closed box, outward-facing, that the camera or a light may sit in.
            2 => {
                let half = Vec3::new(
                    r.random_range(0.2..=1.0),
                    r.random_range(0.2..=1.0),
                    r.random_range(0.2..=1.0),
                );
                let centre = random_point(r, 0.3);
                let rotation = if r.random_bool(0.5) {
                    Quat::IDENTITY
                } else {
                    Quat::from_axis_angle(unit_vector(r), r.random_range(0.0..6.3))
                };
                let positions: Vec<Vec3> = (0..8)
                    .map(|k| {
                        let s = |bit: u32| if k & bit != 0 { 1.0 } else { -1.0 };
                        centre + rotation * (half * Vec3::new(s(1), s(2), s(4)))
                    })
                    .collect();
                let quads = [
                    [0, 2, 3, 1],
                    [4, 5, 7, 6],
                    [0, 1, 5, 4],
                    [2, 6, 7, 3],
                    [0, 4, 6, 2],
                    [1, 3, 7, 5],
                ];
                let indices: Vec<[u32; 3]> = quads
                    .iter()
                    .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
                    .collect();
                let one = material(r);
                let materials = vec![one; indices.len()];
                spec.meshes.push((positions, indices, materials));
            }
            // Degenerates: zero-area, collinear, slivers, needles.
            3 => {
                for _ in 0..r.random_range(1..=8) {
                    let a = random_point(r, 1.0);
                    let b = a + random_point(r, 0.8);
                    let tri = match r.random_range(0..4) {
                        0 => [a, a, b],
                        1 => [a, a, a],
                        2 => [a, b, a + (b - a) * r.random_range(-0.5..=1.5f32)],
                        _ => {
                            let m = a.lerp(b, r.random_range(0.0..=1.0f32));
                            [a, b, m + unit_vector(r) * 1e-5]
                        }
                    };
                    spec.triangles.push((tri, material(r)));
                }
            }
            // Coplanar overlapping copies of a triangle: same corners (either winding), or
            // another triangle of its plane overlapping it.
            4 => {
                let c = random_point(r, 0.8);
                let tri = [0; 3].map(|_| c + random_point(r, 0.7));
                spec.triangles.push((tri, material(r)));
                for _ in 0..r.random_range(1..=3) {
                    let copy = match r.random_range(0..3) {
                        0 => tri,
                        1 => [tri[0], tri[2], tri[1]],
                        _ => {
                            let w = |r: &mut StdRng| {
                                let (s, t) =
                                    (r.random_range(-0.3..=1.0f32), r.random_range(-0.3..=1.0f32));
                                tri[0] + (tri[1] - tri[0]) * s + (tri[2] - tri[0]) * t
                            };
                            [w(r), w(r), w(r)]
                        }
                    };
                    spec.triangles.push((copy, material(r)));
                }
            }
            // A fan around one vertex (shared vertex, watertight at the centre).
            _ => {
                let centre = random_point(r, 0.5);
                let n = unit_vector(r);
                let u = n.any_orthonormal_vector();
                let v = n.cross(u);
                let count = r.random_range(3..=12u32);
                let radius = r.random_range(0.2..=1.0f32);
                let mut positions = vec![centre];
                for k in 0..count {
                    let a = k as f32 / count as f32 * std::f32::consts::TAU;
                    positions.push(
                        centre
                            + (u * a.cos() + v * a.sin()) * radius
                            + n * r.random_range(-0.2..=0.2),
                    );
                }
                let indices: Vec<[u32; 3]> = (0..count)
                    .map(|k| [0, 1 + k, 1 + (k + 1) % count])
                    .collect();
                let materials = indices.iter().map(|_| material(r)).collect();
                spec.meshes.push((positions, indices, materials));
            }
        }
    }
}

fn random_scene(r: &mut StdRng, notes: &mut String) -> SceneSpec {
    let material_count = r.random_range(1..=3);
    let materials: Vec<Material> = (0..material_count).map(|i| random_material(r, i)).collect();
    let mut spec = SceneSpec {
        triangles: Vec::new(),
        meshes: Vec::new(),
        materials,
        lights: Vec::new(),
        camera: Camera {
            eye: Vec3::Z,
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_degrees: 45.0,
            width: 1,
            height: 1,
        },
    };
    random_geometry(r, material_count as u32, &mut spec);
    // Scale and offset.
    let scale = match r.random_range(0..4) {
        0 => 10f32.powf(r.random_range(-3.0..=3.0)),
        _ => 1.0,
    };
    let offset = match r.random_range(0..5) {
        0 => Vec3::new(
            r.random_range(1e4..=1e6) * if r.random_bool(0.5) { 1.0 } else { -1.0 },
            r.random_range(-1e4..=1e4),
            r.random_range(1e4..=1e6),
        ),
        1 => random_point(r, 50.0),
        _ => Vec3::ZERO,
    };
    let _ = writeln!(notes, "scale {scale}, offset {offset:?}");
    let place = |p: Vec3| p * scale + offset;
    for t in &mut spec.triangles {
        t.0 = t.0.map(place);
    }
    for (positions, _, _) in &mut spec.meshes {
        for p in positions {
            *p = place(*p);
        }
    }
    let points = spec.all_corners();
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6 * scale);
    let any_triangle = |r: &mut StdRng| {
        let total = points.len() / 3;
        let t = r.random_range(0..total.max(1));
        [points[3 * t], points[3 * t + 1], points[3 * t + 2]]
    };
    // Camera.
    let (eye, target) = match r.random_range(0..9) {
        0 | 1 => {
            let eye = centre + unit_vector(r) * radius * r.random_range(1.2..=4.0);
            (eye, centre + random_point(r, 0.3 * radius))
        }
        2 => {
            let eye = centre + random_point(r, 0.7 * radius);
            let [a, b, c] = any_triangle(r);
            let target = if r.random_bool(0.7) {
                (a + b + c) / 3.0
            } else {
                eye + unit_vector(r)
            };
            (eye, target)
        }
        3 => {
            let a = axis(r);
            (centre + a * radius * 2.5, centre)
        }
        5 => {
            // On the line through a triangle's edge, looking along it: rays run along the
            // edge (and its neighbours' shared edge).
            let [a, b, _] = any_triangle(r);
            let eye = a + (a - b) * r.random_range(0.05..=2.0f32);
            (eye, if r.random_bool(0.5) { b } else { a })
        }
        6 => {
            // In a triangle's plane, looking across it edge-on.
            let [a, b, c] = any_triangle(r);
            let p = (a + b + c) / 3.0;
            let in_plane =
                (b - a) * r.random_range(-1.0..=1.0f32) + (c - a) * r.random_range(-1.0..=1.0f32);
            let eye = p + in_plane.try_normalize().unwrap_or(Vec3::X)
                * radius
                * r.random_range(0.5..=3.0f32);
            (eye, p)
        }
        7 => {
            // The camera near the world origin, the geometry wherever the offset put it
            // (up to 1e6 away).
            let eye = random_point(r, 2.0 * scale);
            (eye, centre + random_point(r, 0.3 * radius))
        }
        8 => {
            // Every triangle behind the camera.
            let away = unit_vector(r);
            let eye = centre + away * radius * r.random_range(1.05..=3.0f32);
            (eye, eye + away * radius)
        }
        _ => {
            // Grazing or just in front of a triangle: geometry crosses the near plane.
            let [a, b, c] = any_triangle(r);
            let p = (a + b + c) / 3.0;
            let eye = p + unit_vector(r) * radius * 10f32.powf(r.random_range(-5.0..=-1.0));
            let [a, b, c] = any_triangle(r);
            (eye, (a + b + c) / 3.0 + unit_vector(r) * radius * 0.1)
        }
    };
    // Far from the origin the target must be a few ulps of the eye away (`Camera::problem`).
    let view = (target - eye).try_normalize().unwrap_or(Vec3::X);
    let target = eye + view * (target - eye).length().max(1e-4 * eye.length()).max(1e-30);
    let up = if r.random_bool(0.5) {
        Vec3::Y
    } else {
        unit_vector(r)
    };
    let fov = match r.random_range(0..4) {
        0 => [0.5, 1.0, 120.0, 150.0, 179.0][r.random_range(0..5)],
        _ => r.random_range(10.0..=100.0),
    };
    spec.camera = Camera {
        eye,
        target,
        up,
        fov_y_degrees: fov,
        width: 1,
        height: 1,
    };
    if spec.camera.problem().is_some() {
        spec.camera.up = if (target - eye).normalize().y.abs() > 0.9 {
            Vec3::X
        } else {
            Vec3::Y
        };
    }
    // Lights.
    // Now and then more than 32 lights: the shadow mask's second word.
    let light_count = if r.random_bool(0.05) {
        r.random_range(33..=35)
    } else {
        r.random_range(0..=3)
    };
    for i in 0..light_count {
        let position = match r.random_range(0..4) {
            0 | 1 => centre + unit_vector(r) * radius * r.random_range(1.1..=3.0),
            2 => centre + random_point(r, 0.6 * radius),
            _ => {
                // On a surface.
                let [a, b, c] = any_triangle(r);
                let (u, v) = (r.random_range(0.0..=0.5f32), r.random_range(0.0..=0.5f32));
                a + (b - a) * u + (c - a) * v
            }
        };
        let kind = if r.random_bool(0.3) {
            let outer = r.random_range(0.1..=1.5f32);
            LightKind::Spot {
                inner_cone: outer * r.random_range(0.0..=1.0f32),
                outer_cone: outer,
            }
        } else {
            LightKind::Point
        };
        let direction = (centre - position).try_normalize().unwrap_or(Vec3::NEG_Y);
        spec.lights.push(Light {
            name: format!("l{i}"),
            kind,
            position,
            direction,
            color: [1.0, 1.0, 1.0],
            intensity: r.random_range(0.1..=50.0) * radius * radius,
            range: r
                .random_bool(0.2)
                .then(|| radius * r.random_range(0.5..=4.0f32)),
        });
    }
    spec
}

fn random_options(r: &mut StdRng) -> RenderOptions {
    let (width, height) = match r.random_range(0..6) {
        0 => (1, 1),
        1 => (1, r.random_range(2..=40)),
        2 => (r.random_range(2..=40), 1),
        3 => (17, 5),
        _ => (r.random_range(2..=40), r.random_range(2..=40)),
    };
    let mut o = RenderOptions {
        width,
        height,
        ..Default::default()
    };
    loop {
        o.grid.tile_size = [1, 2, 4, 8, 16][r.random_range(0..5)];
        o.tiles_per_group = r.random_range(1..=4);
        o.grid.slice_count = [1, 2, 3, 8, 17, 64][r.random_range(0..6)];
        let side = o.grid.tile_size * o.tiles_per_group;
        if side * side <= 256
            && trace_loop_bound(o.grid.tile_size, o.tiles_per_group, o.grid.slice_count)
                <= LOOP_ITERATION_LIMIT
        {
            break;
        }
    }
    o.grid.spacing = if r.random_bool(0.5) {
        SliceSpacing::Uniform
    } else {
        SliceSpacing::Geometric
    };
    o.trace_variant =
        [None, Some(TraceVariant::Staged), Some(TraceVariant::Direct)][r.random_range(0..3)];
    o.accel = [Accel::Grids, Accel::Uniform, Accel::Bvh][r.random_range(0..3)];
    if r.random_bool(0.2) {
        // Tiles of one camera, stitched.
        o.max_tile_pixels = Some(r.random_range(1..=u64::from(width * height)));
    }
    if r.random_bool(0.2) {
        o.grid.near_clip = 10f32.powf(r.random_range(-6.0..=0.0));
    }
    o.bounces = r.random_range(0..=2);
    o.secondary = if r.random_bool(0.5) {
        Secondary::Ivw
    } else {
        Secondary::Ec
    };
    o
}

// ---------------------------------------------------------------------------------------
// Frame checks.

/// Where two frames differ, if they do: the first output and pixel, with both values.
fn frame_difference(a: &Frame, b: &Frame) -> Option<String> {
    fn first<T: PartialEq + std::fmt::Debug>(what: &str, x: &[T], y: &[T]) -> Option<String> {
        if x.len() != y.len() {
            return Some(format!("{what}: {} vs {} values", x.len(), y.len()));
        }
        let i = x.iter().zip(y).position(|(p, q)| p != q)?;
        Some(format!("{what} of pixel {i}: {:?} vs {:?}", x[i], y[i]))
    }
    let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let (p, q) = (&a.aovs, &b.aovs);
    let found: Vec<String> = [
        first("rgba8", &a.rgba8, &b.rgba8),
        first(
            "linear",
            &bits(a.linear.as_flattened()),
            &bits(b.linear.as_flattened()),
        ),
        first("depth", &bits(&p.depth), &bits(&q.depth)),
        first("prim", &p.prim, &q.prim),
        first(
            "normal",
            &bits(p.normal.as_flattened()),
            &bits(q.normal.as_flattened()),
        ),
        first("heat", &p.heat, &q.heat),
        first(
            "barycentric",
            &bits(p.barycentric.as_flattened()),
            &bits(q.barycentric.as_flattened()),
        ),
        first("shadow", &p.shadow, &q.shadow),
        first("light_mask", &p.light_mask, &q.light_mask),
        first("bounce1_prim", &p.bounce1_prim, &q.bounce1_prim),
        first(
            "bounce1_depth",
            &bits(&p.bounce1_depth),
            &bits(&q.bounce1_depth),
        ),
    ]
    .into_iter()
    .flatten()
    .collect();
    (!found.is_empty()).then(|| found.join("; "))
}

/// Rays on which the CPU BVH's own triangle is not hit in f64 while the GPU's answer is
/// plausible in f64 (its triangle is hit in f64, or it missed): the reference's f32 `t` of an
/// ill-conditioned triangle (a needle seen from a millimetre away) is off by more than the
/// tolerance, and only the exact answer could settle the ray. Counted and printed, not failed.
static DISPUTES: AtomicUsize = AtomicUsize::new(0);

/// `check_hit`, except for the disputes above.
fn agree(set: &TriangleSet, ray: &TestRay, got: &RayHit, want: &RayHit) -> Result<(), String> {
    match check_hit(set, ray, got, want) {
        Err(e) if e.starts_with("CPU's triangle is not hit in f64") => {
            DISPUTES.fetch_add(1, Ordering::Relaxed);
            eprintln!("dispute (the CPU's f32 hit is not one in f64): {ray:?}: {e}");
            Ok(())
        }
        other => other,
    }
}

struct Reference<'a> {
    set: &'a TriangleSet,
    bvh: Bvh<'a>,
}

fn check_primary(
    scene: &Scene,
    options: &RenderOptions,
    frame: &Frame,
    reference: &Reference,
) -> Result<(), String> {
    let projection = scene
        .frame_inputs(0.0)
        .camera
        .with_resolution(options.width, options.height)
        .projection()
        .map_err(|e| format!("projection: {e}"))?;
    for i in 0..(options.width * options.height) as usize {
        let ray = pixel_test_ray(&projection, options.grid.near_clip, i);
        let want = reference
            .bvh
            .closest_hit(ray.origin, ray.dir, ray.t_min, ray.t_max, ray.cull);
        let a = &frame.aovs;
        let got = RayHit {
            t: a.depth[i],
            triangle: a.prim[i],
            u: a.barycentric[i][0],
            v: a.barycentric[i][1],
        };
        agree(reference.set, &ray, &got, &want)
            .map_err(|e| format!("primary hit of pixel {i}: {e}"))?;
    }
    Ok(())
}

/// The shadow mask against the reference, ties verified in f64 (the rule of
/// `common::shadows`, without its share limit, which means little on a handful of pixels).
fn check_shadow_mask(
    scene: &Scene,
    options: &RenderOptions,
    frame: &Frame,
    reference: &Reference,
) -> Result<usize, String> {
    let triangles = reference.set.vertices();
    let inputs = scene.frame_inputs(0.0);
    let lights: Vec<GpuLight> = inputs.lights.iter().map(|l| l.to_gpu()).collect();
    let projection = inputs
        .camera
        .with_resolution(options.width, options.height)
        .projection()
        .map_err(|e| format!("projection: {e}"))?;
    let mut ties = 0;
    for y in 0..options.height {
        for x in 0..options.width {
            let pixel = (y * options.width + x) as usize;
            let prim = frame.aovs.prim[pixel];
            for (index, light) in lights.iter().enumerate() {
                let got = frame.aovs.light_sees(pixel, index as u32);
                if prim == u32::MAX {
                    if got {
                        return Err(format!("pixel {x},{y} misses but light {index} sees it"));
                    }
                    continue;
                }
                let corners = triangles[prim as usize];
                let [u, v] = frame.aovs.barycentric[pixel];
                let ray = shadow_ray(corners, u, v, projection.pixel_ray(x, y), light);
                let want = ray.is_some_and(|r| light_visible(&reference.bvh, &r));
                if got != want {
                    let tie = reach_tie(corners, u, v, light)
                        || ray.is_some_and(|r| is_tie(triangles, &r));
                    if !tie {
                        return Err(format!(
                            "pixel {x},{y} light {index}: GPU sees {got}, reference {want}, \
                             and the ray is no tie (ray {ray:?})"
                        ));
                    }
                    ties += 1;
                }
            }
        }
    }
    Ok(ties)
}

/// Checks one rendered frame of `scene` (see the module docs).
fn check_frame(scene: &Scene, options: &RenderOptions, frame: &Frame) -> Result<String, String> {
    let triangles = scene.world_triangles(0.0);
    let set = common::hits::scene_triangle_set(scene, 0.0).map_err(|e| e.to_string())?;
    let reference = Reference {
        bvh: Bvh::build(&set),
        set: &set,
    };
    check_primary(scene, options, frame, &reference)?;
    let ties = check_shadow_mask(scene, options, frame, &reference)?;
    if options.bounces > 0 {
        let bounce_set = TriangleSet::new(&triangles, &vec![true; triangles.len()])
            .map_err(|e| e.to_string())?;
        let bounce_bvh = Bvh::build(&bounce_set);
        common::bounces::check_bounce1(scene, frame, &bounce_set, &bounce_bvh, agree)?;
    }
    Ok(format!(
        "{} hits, {ties} shadow ties, {} redone",
        frame.aovs.prim.iter().filter(|&&p| p != u32::MAX).count(),
        frame.stats.redone
    ))
}

/// Renders every scene of one case with one renderer and checks each frame, then renders
/// the first again with that renderer and with a fresh one: all three must be identical.
/// On failure: the index of the scene at fault and why.
fn check_frame_case(
    specs: &[SceneSpec],
    options: &RenderOptions,
) -> Result<Vec<String>, (usize, String)> {
    let scenes = specs
        .iter()
        .enumerate()
        .map(|(i, s)| s.build().map_err(|e| (i, e)))
        .collect::<Result<Vec<_>, _>>()?;
    let new_renderer =
        || Renderer::new(gpu(), options.clone()).map_err(|e| (0, format!("renderer refused: {e}")));
    let mut renderer = new_renderer()?;
    let mut frames = Vec::new();
    let mut summaries = Vec::new();
    for (i, scene) in scenes.iter().enumerate() {
        let frame = renderer
            .render(scene, 0.0)
            .map_err(|e| (i, format!("render failed: {e}")))?;
        summaries.push(check_frame(scene, options, &frame).map_err(|e| (i, e))?);
        frames.push(frame);
    }
    let again = renderer
        .render(&scenes[0], 0.0)
        .map_err(|e| (0, format!("render failed: {e}")))?;
    if let Some(d) = frame_difference(&frames[0], &again) {
        return Err((0, format!("rendered again by the same renderer: {d}")));
    }
    let fresh = new_renderer()?
        .render(&scenes[0], 0.0)
        .map_err(|e| (0, format!("render failed: {e}")))?;
    if let Some(d) = frame_difference(&frames[0], &fresh) {
        return Err((0, format!("a used and a fresh renderer differ: {d}")));
    }
    Ok(summaries)
}

fn describe_options(o: &RenderOptions) -> String {
    format!(
        "size {}x{} (tiles of at most {:?} pixels), tile {} x k {}, {} slices {:?}, near {}, \
         variant {:?}, accel {:?}, bounces {}, secondary {:?}",
        o.width,
        o.height,
        o.max_tile_pixels,
        o.grid.tile_size,
        o.tiles_per_group,
        o.grid.slice_count,
        o.grid.spacing,
        o.grid.near_clip,
        o.trace_variant,
        o.accel,
        o.bounces,
        o.secondary
    )
}

/// Scenes rendered by each frame case's renderer (compiling one costs more than a frame).
const SCENES_PER_CASE: usize = 3;

fn run_frames(execs: u64) {
    let seed = seed();
    let mut passed = 0;
    for case in cases(execs) {
        let mut r = case_rng(seed, case, 0xf4a3e);
        let options = random_options(&mut r);
        let mut notes = vec![String::new(); SCENES_PER_CASE];
        let specs: Vec<SceneSpec> = notes.iter_mut().map(|n| random_scene(&mut r, n)).collect();
        let describe = |i: usize| {
            format!(
                "{}\nscene {i} of {SCENES_PER_CASE}: {}{}",
                describe_options(&options),
                notes[i],
                specs[i].describe()
            )
        };
        let start = std::time::Instant::now();
        match std::panic::catch_unwind(|| check_frame_case(&specs, &options)) {
            Ok(Ok(summaries)) => {
                passed += 1;
                if std::env::var_os("GRIDRT_FUZZ_VERBOSE").is_some() {
                    eprintln!(
                        "case {case} ({:.2} s): {}; {}",
                        start.elapsed().as_secs_f64(),
                        summaries.join(", "),
                        describe_options(&options)
                    );
                }
            }
            Ok(Err((i, reason))) => fail("frames", seed, case, &describe(i), &reason),
            Err(panic) => {
                let reason = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                let all: Vec<String> = (0..SCENES_PER_CASE).map(describe).collect();
                fail(
                    "frames",
                    seed,
                    case,
                    &all.join("\n"),
                    &format!("panicked: {reason}"),
                )
            }
        }
    }
    eprintln!(
        "{passed} frame cases passed (seed {seed}); {} disputed rays",
        DISPUTES.load(Ordering::Relaxed)
    );
}

// ---------------------------------------------------------------------------------------
// Tracer checks.

fn random_rays(r: &mut StdRng, centre: Vec3, radius: f32, count: usize) -> Vec<Ray> {
    (0..count)
        .map(|_| {
            let origin = match r.random_range(0..3) {
                0 => centre + random_point(r, radius),
                _ => centre + unit_vector(r) * radius * r.random_range(1.0..=3.0),
            };
            let mut direction = match r.random_range(0..4) {
                0 => axis(r),
                1 => (centre + random_point(r, 0.5 * radius) - origin)
                    .try_normalize()
                    .unwrap_or(Vec3::X),
                _ => unit_vector(r),
            };
            direction *= match r.random_range(0..8) {
                0 => 1e-3,
                1 => 1e3,
                2 => radius,
                3 => [1e-20, 1e20, 1e-36, 1e30][r.random_range(0..4)],
                _ => 1.0,
            };
            // In f64: the squared length of a tiny or huge direction leaves f32.
            let reach = (4.0 * f64::from(radius) / direction.as_dvec3().length())
                .min(f64::from(f32::MAX) / 8.0) as f32;
            let (t_min, t_max) = match r.random_range(0..6) {
                0 => (0.0, f32::INFINITY),
                1 => (r.random_range(0.0..=reach), r.random_range(0.0..=reach)),
                2 => (f32::NEG_INFINITY, f32::INFINITY),
                3 => (-reach, r.random_range(0.0..=reach)),
                4 => (
                    r.random_range(0.0..=reach),
                    r.random_range(0.0..=reach) * 0.0,
                ),
                _ => (0.0, reach * 0.5),
            };
            Ray {
                origin: origin.into(),
                t_min,
                direction: direction.into(),
                t_max,
            }
        })
        .collect()
}

fn check_trace_case(seed: u64, case: u64) -> Result<String, String> {
    let mut r = case_rng(seed, case, 0x7ace);
    let mut notes = String::new();
    let spec = random_scene(&mut r, &mut notes);
    let mut triangles: Vec<[Vec3; 3]> = spec.triangles.iter().map(|t| t.0).collect();
    for (positions, indices, _) in &spec.meshes {
        triangles.extend(indices.iter().map(|i| i.map(|k| positions[k as usize])));
    }
    let points: Vec<Vec3> = triangles.iter().flatten().copied().collect();
    let (lo, hi) = points.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), &p| (lo.min(p), hi.max(p)),
    );
    let centre = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-3);
    let count = [1, 7, 300, 1000][r.random_range(0..4)];
    let rays = random_rays(&mut r, centre, radius, count);
    let secondary = if r.random_bool(0.5) {
        Secondary::Ivw
    } else {
        Secondary::Ec
    };
    // A soup (every triangle double-sided) or the scene with its materials, culling the
    // back faces of single-sided ones or not.
    let from_scene = r.random_bool(0.5);
    let cull_back_faces = from_scene && r.random_bool(0.5);
    let mut tracer = Tracer::new(
        gpu(),
        TracerOptions {
            secondary,
            cull_back_faces,
            ..Default::default()
        },
    )
    .map_err(|e| format!("tracer refused: {e}"))?;
    let double_sided = if from_scene {
        let scene = spec.build()?;
        tracer
            .load_scene(&scene, 0.0)
            .map_err(|e| format!("load failed: {e}"))?;
        scene
            .geometry
            .triangles
            .iter()
            .map(|t| scene.materials[t.material as usize].double_sided)
            .collect()
    } else {
        tracer
            .load_triangles(&triangles)
            .map_err(|e| format!("load failed: {e}"))?;
        vec![true; triangles.len()]
    };
    let cull = if cull_back_faces {
        CullMode::SingleSidedBackFaces
    } else {
        CullMode::None
    };
    let set = TriangleSet::new(&triangles, &double_sided).map_err(|e| e.to_string())?;
    let bvh = Bvh::build(&set);
    let got = tracer
        .closest_hits(&rays)
        .map_err(|e| format!("closest_hits failed: {e}"))?;
    let any = tracer
        .any_hits(&rays)
        .map_err(|e| format!("any_hits failed: {e}"))?;
    let describe = |i: usize| {
        format!(
            "ray {i} {:?} of {count}, {secondary:?}, scene {from_scene}, cull {cull_back_faces}, \
             {notes}",
            rays[i]
        )
    };
    for (i, ray) in rays.iter().enumerate() {
        let test = TestRay {
            origin: Vec3::from(ray.origin),
            dir: Vec3::from(ray.direction),
            t_min: ray.t_min,
            t_max: ray.t_max,
            cull,
        };
        let want = bvh.closest_hit(test.origin, test.dir, ray.t_min, ray.t_max, cull);
        agree(&set, &test, &got[i], &want).map_err(|e| format!("{}: {e}", describe(i)))?;
        let want_any = bvh.any_hit_culled(test.origin, test.dir, ray.t_min, ray.t_max, cull);
        // A disagreement must be a graze: the side that hit may as well have missed.
        let graze = if any[i] {
            got[i].is_hit() && check_hit(&set, &test, &got[i], &RayHit::MISS).is_ok()
        } else {
            check_hit(&set, &test, &RayHit::MISS, &want).is_ok()
        };
        if any[i] != want_any && !graze {
            return Err(format!(
                "{}: any-hit {} but the CPU BVH says {want_any}",
                describe(i),
                any[i]
            ));
        }
    }
    // Bad rays are refused with the index of the first one.
    let bad = r.random_range(0..count);
    let mut broken = rays.clone();
    let kind = r.random_range(0..5);
    match kind {
        0 => broken[bad].origin[r.random_range(0..3)] = f32::NAN,
        1 => broken[bad].direction[r.random_range(0..3)] = f32::INFINITY,
        2 => broken[bad].direction = [0.0; 3],
        3 => broken[bad].direction = broken[bad].direction.map(|c| c.signum() * 1e-39),
        _ => broken[bad].t_max = f32::NAN,
    }
    match tracer.closest_hits(&broken) {
        Err(e) if e.to_string().contains(&format!("ray {bad}:")) => {}
        other => {
            return Err(format!(
                "bad ray {bad} (kind {kind}) gave {:?} instead of an error naming it",
                other.map(|h| h.len())
            ))
        }
    }
    Ok(format!("{count} rays, {} triangles", triangles.len()))
}

fn run_traces(execs: u64) {
    let seed = seed();
    for case in cases(execs) {
        match std::panic::catch_unwind(|| check_trace_case(seed, case)) {
            Ok(Ok(_)) => {}
            Ok(Err(reason)) => fail("traces", seed, case, "", &reason),
            Err(_) => fail("traces", seed, case, "", "panicked"),
        }
    }
}

#[test]
fn fuzz_frames_short() {
    run_frames(SHORT_FRAMES);
}

#[test]
fn fuzz_traces_short() {
    run_traces(SHORT_TRACES);
}

/// Long run: `GRIDRT_FUZZ_EXECS=2000 nice -n 10 cargo test --release --test fuzz_frames -- --ignored --nocapture fuzz_frames_long`.
#[test]
#[ignore = "long fuzz run; GRIDRT_FUZZ_EXECS sets the executions"]
fn fuzz_frames_long() {
    run_frames(env_u64("GRIDRT_FUZZ_EXECS").unwrap_or(2000));
}

/// Long run: `GRIDRT_FUZZ_EXECS=2000 nice -n 10 cargo test --release --test fuzz_frames -- --ignored --nocapture fuzz_traces_long`.
#[test]
#[ignore = "long fuzz run; GRIDRT_FUZZ_EXECS sets the executions"]
fn fuzz_traces_long() {
    run_traces(env_u64("GRIDRT_FUZZ_EXECS").unwrap_or(2000));
}

// ---------------------------------------------------------------------------------------
// Views the random cameras rarely hit exactly.

/// A glTF of one unit quad in z = 0 with a single-sided material, drawn by two nodes (one
/// mirrored in x, so that its winding is flipped back to face +z), and a camera node at
/// `camera_translation` with `camera_rotation` (glTF cameras look down their local -z).
fn single_sided_gltf(
    dir: &Path,
    camera_translation: [f32; 3],
    camera_rotation: [f32; 4],
) -> std::path::PathBuf {
    let mut bytes = Vec::new();
    for v in [
        [0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        for c in v {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u32, 1, 2, 0, 2, 3] {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("quad.bin"), &bytes).unwrap();
    let [tx, ty, tz] = camera_translation;
    let [rx, ry, rz, rw] = camera_rotation;
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0,1,2]}}],
"nodes":[{{"mesh":0}},{{"mesh":0,"scale":[-1,1,1]}},
{{"camera":0,"translation":[{tx},{ty},{tz}],"rotation":[{rx},{ry},{rz},{rw}]}}],
"cameras":[{{"type":"perspective","perspective":{{"yfov":0.9,"znear":0.01}}}}],
"materials":[{{"doubleSided":false}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"material":0}}]}}],
"buffers":[{{"byteLength":{},"uri":"quad.bin"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":24}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5125,"count":6,"type":"SCALAR"}}]}}"#,
        bytes.len()
    );
    let path = dir.join("single_sided.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

/// Single-sided glTF quads (one node mirrored) seen from the front, from behind (culled:
/// nothing is hit) and edge-on from within their plane, through every accelerator, pixel
/// by pixel against the CPU BVH.
#[test]
fn single_sided_gltf_quads_from_front_behind_and_edge_on() {
    let dir = ScratchDir::new("fuzz-views");
    let half_turn_y = [0.0, 1.0, 0.0, 0.0];
    let quarter_turn_y = [
        0.0,
        std::f32::consts::FRAC_1_SQRT_2,
        0.0,
        std::f32::consts::FRAC_1_SQRT_2,
    ];
    let views = [
        ("front", [0.0, 0.5, 3.0], [0.0, 0.0, 0.0, 1.0], Some(true)),
        ("behind", [0.0, 0.5, -3.0], half_turn_y, Some(false)),
        ("edge-on", [3.0, 0.5, 0.0], quarter_turn_y, None),
    ]
    .map(|(view, translation, rotation, hits)| {
        let scene = Scene::load(single_sided_gltf(&dir.join(view), translation, rotation)).unwrap();
        assert!(scene.materials.iter().all(|m| !m.double_sided));
        (view, scene, hits)
    });
    for accel in [Accel::Grids, Accel::Uniform, Accel::Bvh] {
        let options = RenderOptions {
            width: 24,
            height: 16,
            accel,
            bounces: 0,
            ..Default::default()
        };
        let mut renderer = Renderer::new(gpu(), options.clone()).unwrap();
        for (view, scene, hits) in &views {
            let frame = renderer.render(scene, 0.0).unwrap();
            check_frame(scene, &options, &frame)
                .unwrap_or_else(|e| panic!("{view}, {accel:?}: {e}"));
            let hit = frame.aovs.prim.iter().filter(|&&p| p != u32::MAX).count();
            if let Some(expected) = hits {
                assert_eq!(hit > 0, *expected, "{view}, {accel:?}: {hit} pixels hit");
            }
        }
    }
}

/// Exact views at a larger size than the random cases: needles across every tile, an eye
/// exactly in the plane of a floor (y = 0) and of a fan whose edges lie on the view axis,
/// geometry 1e6 away from a camera at the origin, and everything behind the camera; each
/// through every accelerator with bounces, pixel by pixel against the CPU BVH.
#[test]
fn exact_edge_views_against_the_cpu_bvh() {
    let mut mirror = Material::diffuse("mirror", [0.6, 0.6, 0.6]);
    mirror.mirror = [0.5; 3];
    mirror.double_sided = false;
    let materials = vec![Material::diffuse("grey", [0.8; 3]), mirror];
    let light = |position: Vec3| Light {
        name: "lamp".into(),
        kind: LightKind::Point,
        position,
        direction: Vec3::NEG_Y,
        color: [1.0; 3],
        intensity: position.length_squared().max(1.0),
        range: None,
    };
    let camera = |eye: Vec3, target: Vec3| Camera {
        eye,
        target,
        up: Vec3::Y,
        fov_y_degrees: 50.0,
        width: 1,
        height: 1,
    };
    let floor = |y: f32| {
        let c =
            [[-2.0, -2.0], [2.0, -2.0], [2.0, 2.0], [-2.0, 2.0]].map(|[x, z]| Vec3::new(x, y, z));
        (c.to_vec(), vec![[0, 2, 1], [0, 3, 2]], vec![0, 1])
    };
    // Needles from one side of the view to the other, some 1e-5 wide.
    let needles: Vec<([Vec3; 3], u32)> = (0..12)
        .map(|i| {
            let a = i as f32 * 0.5;
            let (s, c) = a.sin_cos();
            let width = if i % 2 == 0 { 1e-5 } else { 2e-3 };
            let p = Vec3::new(3.0 * c, 3.0 * s, -0.1 * i as f32);
            ([p, -p, Vec3::new(-s, c, 0.0) * width], (i % 2) as u32)
        })
        .collect();
    // Fins around the +x axis, all sharing the edge on it that the centre pixel looks down
    // (the eye lies in every fin's plane).
    let fan: Vec<([Vec3; 3], u32)> = (0..6)
        .map(|i| {
            let (s, c) = (i as f32 * std::f32::consts::TAU / 6.0).sin_cos();
            (
                [Vec3::X, Vec3::new(4.0, 0.0, 0.0), Vec3::new(2.0, c, s)],
                i % 2,
            )
        })
        .collect();
    let far = Vec3::new(1e6, 2e5, -1e6);
    let views: Vec<(&str, SceneSpec)> = vec![
        (
            "needles",
            SceneSpec {
                triangles: needles,
                meshes: vec![floor(-1.0)],
                materials: materials.clone(),
                lights: vec![light(Vec3::new(0.5, 3.0, 2.0))],
                camera: camera(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO),
            },
        ),
        (
            "eye in the floor's plane",
            SceneSpec {
                triangles: vec![],
                meshes: vec![floor(0.0), floor(0.5)],
                materials: materials.clone(),
                lights: vec![light(Vec3::new(0.0, 0.25, 0.0))],
                camera: camera(Vec3::new(0.0, 0.0, 4.0), Vec3::new(0.0, 0.0, 0.0)),
            },
        ),
        (
            "along a fan's edges",
            SceneSpec {
                triangles: fan,
                meshes: vec![],
                materials: materials.clone(),
                lights: vec![light(Vec3::new(0.0, 2.0, 0.0))],
                camera: camera(Vec3::ZERO, Vec3::X),
            },
        ),
        (
            "1e6 from the origin",
            SceneSpec {
                triangles: vec![],
                meshes: vec![{
                    let (p, i, m) = floor(0.0);
                    (p.iter().map(|&v| v * 1e4 + far).collect(), i, m)
                }],
                materials: materials.clone(),
                lights: vec![light(far + Vec3::new(0.0, 3.0, 0.0))],
                camera: Camera {
                    fov_y_degrees: 1.0,
                    ..camera(Vec3::new(0.3, 1.0, -0.2), far)
                },
            },
        ),
        (
            "all behind",
            SceneSpec {
                triangles: vec![],
                meshes: vec![floor(0.0)],
                materials,
                lights: vec![light(Vec3::new(0.0, 3.0, 0.0))],
                camera: camera(Vec3::new(0.0, 1.0, 3.0), Vec3::new(0.0, 1.0, 4.0)),
            },
        ),
    ];
    let scenes: Vec<(&str, Scene)> = views
        .iter()
        .map(|(name, spec)| (*name, spec.build().unwrap()))
        .collect();
    for accel in [Accel::Grids, Accel::Uniform, Accel::Bvh] {
        // Odd sizes: the centre pixel's ray is the view axis exactly.
        let options = RenderOptions {
            width: 47,
            height: 31,
            accel,
            bounces: 1,
            ..Default::default()
        };
        let mut renderer = Renderer::new(gpu(), options.clone()).unwrap();
        for (name, scene) in &scenes {
            let frame = renderer.render(scene, 0.0).unwrap();
            let summary = check_frame(scene, &options, &frame)
                .unwrap_or_else(|e| panic!("{name}, {accel:?}: {e}"));
            let hit = frame.aovs.prim.iter().filter(|&&p| p != u32::MAX).count();
            // Every fin's plane holds the eye: all its rays graze, and nothing is hit.
            let none = matches!(*name, "all behind" | "along a fan's edges");
            assert_eq!(hit == 0, none, "{name}, {accel:?}: {summary}");
        }
    }
}
