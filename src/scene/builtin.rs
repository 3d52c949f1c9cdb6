//! The built-in procedural scene, modelled on the paper's test scenes: a room with a mirror
//! floor, a point light and a sweeping spotlight, a spinning mirror box on an orbit, a
//! bouncing glass ball, a sphere deforming through two morph targets ("squash" and "bulge"),
//! and a lumpy mesh of 4,224 triangles that a projectile shatters at t = 3 s into triangles
//! flying on ballistic paths (the Dragon-Bunny collision), so triangle density changes a lot
//! between frames. 15,452 triangles, 8 s at 30 fps, fully deterministic (hash-based jitter).
//!
//! Triangle ids, in order: floor, back wall, left wall, right wall, ceiling (1,152 each),
//! mirror box (12), glass ball (960), morphing sphere (3,968), shattering mesh (4,224),
//! projectile (528).

use std::f32::consts::PI;
use std::path::Path;
use std::sync::Arc;

use glam::Vec3;

use crate::scene::animation::{
    rotation_from_euler_degrees, Channel, ChannelTarget, Fragment, Interpolation, Keyframes,
    LightSource, PaletteSource, RigNode,
};
use crate::scene::builder::{camera_source_keyed, SceneBuilder, Timing};
use crate::scene::geometry::{Binding, MeshData, MorphTarget};
use crate::scene::light::LightKind;
use crate::scene::material::Material;
use crate::scene::procedural::{checker_texture, cuboid, plane, uv_sphere, vertex_normals, Shape};
use crate::scene::Scene;

const DURATION: f32 = 8.0;
const IMPACT_TIME: f32 = 3.0;
const ROOM_HALF: f32 = 6.0;
const ROOM_HEIGHT: f32 = 6.0;
const WALL_SUBDIVISIONS: u32 = 24;
const SHATTER_CENTRE: Vec3 = Vec3::new(-2.5, 1.1, -2.5);

/// Builds the scene. It has no inputs, so construction cannot fail; tests check it.
pub(crate) fn scene() -> Scene {
    let source = Path::new("builtin");
    let mut builder = SceneBuilder::default();
    add_room(&mut builder, source);
    add_mirror_box(&mut builder, source);
    add_glass_ball(&mut builder, source);
    add_morphing_sphere(&mut builder, source);
    add_shattering_mesh(&mut builder, source);
    add_lights_and_camera(&mut builder);
    let timing = Timing {
        start: Some(0.0),
        end: Some(DURATION),
        frame_rate: Some(30.0),
    };
    builder
        .finish(source, timing)
        .expect("the built-in scene is constant and valid")
}

/// A track from constant keys; the built-in keys are hand-checked, so this cannot fail.
fn keys<const N: usize>(
    times: &[f32],
    values: &[[f32; N]],
    interpolation: Interpolation,
) -> Keyframes {
    Keyframes::new(times.to_vec(), values.concat(), N, interpolation)
        .expect("built-in keyframes are well formed")
}

/// Adds a static or animated node under the root and a rigid palette slot for it.
fn add_node(builder: &mut SceneBuilder, translation: Vec3, euler_degrees: Vec3) -> (usize, u32) {
    let node = builder.rig.add_node(RigNode {
        translation,
        rotation: rotation_from_euler_degrees(euler_degrees),
        ..RigNode::identity(None)
    });
    let slot = builder.rig.add_palette(PaletteSource::Node(node));
    (node, slot)
}

fn shape_mesh(name: &str, shape: Shape, material: u32, slot: u32) -> MeshData {
    let count = shape.triangles.len();
    MeshData {
        name: name.into(),
        positions: shape.positions,
        normals: Some(shape.normals),
        uvs: Some(shape.uvs),
        triangles: shape.triangles,
        materials: vec![material; count],
        binding: Binding::Rigid(slot),
        morph_targets: Vec::new(),
        weight_base: 0,
    }
}

fn add_shape(
    builder: &mut SceneBuilder,
    source: &Path,
    name: &str,
    shape: Shape,
    material: u32,
    slot: u32,
) {
    builder
        .add_mesh(shape_mesh(name, shape, material, slot), source)
        .expect("procedural meshes are consistent");
}

fn add_room(builder: &mut SceneBuilder, source: &Path) {
    let floor_material = builder.add_material(Material {
        texture: Some(Arc::new(checker_texture(
            12,
            16,
            [40, 40, 48],
            [200, 200, 190],
        ))),
        mirror: [0.35; 3],
        specular: [0.3; 3],
        shininess: 60.0,
        ..Material::diffuse("mirror floor", [0.9, 0.9, 0.9])
    });
    let wall = builder.add_material(Material::diffuse("wall", [0.75, 0.72, 0.65]));
    let red = builder.add_material(Material::diffuse("red wall", [0.7, 0.15, 0.12]));
    let green = builder.add_material(Material::diffuse("green wall", [0.15, 0.55, 0.2]));
    let size = 2.0 * ROOM_HALF;
    let walls = [
        (
            "floor",
            Vec3::ZERO,
            Vec3::ZERO,
            [size, size],
            floor_material,
        ),
        (
            "back wall",
            Vec3::new(0.0, ROOM_HEIGHT / 2.0, -ROOM_HALF),
            Vec3::new(90.0, 0.0, 0.0),
            [size, ROOM_HEIGHT],
            wall,
        ),
        (
            "left wall",
            Vec3::new(-ROOM_HALF, ROOM_HEIGHT / 2.0, 0.0),
            Vec3::new(0.0, 0.0, -90.0),
            [ROOM_HEIGHT, size],
            red,
        ),
        (
            "right wall",
            Vec3::new(ROOM_HALF, ROOM_HEIGHT / 2.0, 0.0),
            Vec3::new(0.0, 0.0, 90.0),
            [ROOM_HEIGHT, size],
            green,
        ),
        (
            "ceiling",
            Vec3::new(0.0, ROOM_HEIGHT, 0.0),
            Vec3::new(180.0, 0.0, 0.0),
            [size, size],
            wall,
        ),
    ];
    for (name, translation, euler, extent, material) in walls {
        let (_, slot) = add_node(builder, translation, euler);
        add_shape(
            builder,
            source,
            name,
            plane(extent, WALL_SUBDIVISIONS),
            material,
            slot,
        );
    }
}

fn add_mirror_box(builder: &mut SceneBuilder, source: &Path) {
    let material = builder.add_material(Material {
        mirror: [0.85; 3],
        specular: [0.8; 3],
        shininess: 200.0,
        ..Material::diffuse("mirror box", [0.15, 0.15, 0.18])
    });
    let (node, slot) = add_node(builder, Vec3::ZERO, Vec3::ZERO);
    let centre = Vec3::new(2.0, 0.6, 0.5);
    let key_count = 17;
    let times: Vec<f32> = (0..key_count)
        .map(|k| DURATION * k as f32 / (key_count - 1) as f32)
        .collect();
    let orbit: Vec<[f32; 3]> = times
        .iter()
        .map(|t| {
            let angle = 2.0 * PI * t / DURATION;
            (centre + 1.2 * Vec3::new(angle.cos(), 0.0, angle.sin())).to_array()
        })
        .collect();
    builder.rig.channels.push(Channel {
        node,
        target: ChannelTarget::Translation,
        keys: keys(&times, &orbit, Interpolation::Linear),
    });
    builder.rig.channels.push(Channel {
        node,
        target: ChannelTarget::EulerDegrees,
        keys: keys(
            &[0.0, DURATION],
            &[[20.0, 0.0, 0.0], [20.0, 720.0, 0.0]],
            Interpolation::Linear,
        ),
    });
    add_shape(
        builder,
        source,
        "mirror box",
        cuboid([0.8, 0.8, 0.8]),
        material,
        slot,
    );
}

fn add_glass_ball(builder: &mut SceneBuilder, source: &Path) {
    let material = builder.add_material(Material {
        transmission: 0.95,
        ior: 1.5,
        specular: [1.0; 3],
        shininess: 300.0,
        ..Material::diffuse("glass ball", [1.0, 1.0, 1.0])
    });
    let (node, slot) = add_node(builder, Vec3::ZERO, Vec3::ZERO);
    // Bounces of height 1.6 every 1.5 s: a parabola, which a cubic Hermite segment with the
    // exact end slopes (±2h/T_half) reproduces exactly.
    let (radius, height, half_period) = (0.6, 1.6, 0.75);
    let speed = 2.0 * height / half_period;
    let (x, z) = (-0.5, 0.8);
    let mut times = Vec::new();
    let mut values = Vec::new();
    let mut k = 0;
    while k as f32 * half_period <= DURATION + 1e-4 {
        times.push(k as f32 * half_period);
        let on_ground = k % 2 == 0;
        let (y, slope) = if on_ground {
            (radius, speed)
        } else {
            (radius + height, 0.0)
        };
        // in tangent, value, out tangent
        values.push([0.0, -slope, 0.0]);
        values.push([x, y, z]);
        values.push([0.0, slope, 0.0]);
        k += 1;
    }
    builder.rig.channels.push(Channel {
        node,
        target: ChannelTarget::Translation,
        keys: keys(&times, &values, Interpolation::CubicSpline),
    });
    add_shape(
        builder,
        source,
        "glass ball",
        uv_sphere(radius, 32, 16),
        material,
        slot,
    );
}

fn add_morphing_sphere(builder: &mut SceneBuilder, source: &Path) {
    let material = builder.add_material(Material {
        specular: [0.5; 3],
        shininess: 40.0,
        ..Material::diffuse("morphing sphere", [0.9, 0.45, 0.1])
    });
    let (node, slot) = add_node(builder, Vec3::new(2.5, 1.3, -3.0), Vec3::ZERO);
    let sphere = uv_sphere(1.0, 64, 32);
    let squashed: Vec<[f32; 3]> = sphere
        .positions
        .iter()
        .map(|p| [p[0] * 1.35, p[1] * 0.6, p[2] * 1.35])
        .collect();
    let bulged: Vec<[f32; 3]> = sphere
        .positions
        .iter()
        .map(|&p| {
            let p = Vec3::from(p);
            let around = p.z.atan2(p.x);
            let sin_polar_squared = 1.0 - p.y * p.y;
            (p * (1.0 + 0.35 * (0.5 + 0.5 * (4.0 * around).cos()) * sin_polar_squared)).to_array()
        })
        .collect();
    let target = |morphed: &[[f32; 3]]| {
        let normals = vertex_normals(morphed, &sphere.triangles);
        MorphTarget {
            positions: morphed
                .iter()
                .zip(&sphere.positions)
                .map(|(m, p)| (Vec3::from(*m) - Vec3::from(*p)).to_array())
                .collect(),
            normals: Some(
                normals
                    .iter()
                    .zip(&sphere.normals)
                    .map(|(m, n)| (Vec3::from(*m) - Vec3::from(*n)).to_array())
                    .collect(),
            ),
        }
    };
    let morph_targets = vec![target(&squashed), target(&bulged)];
    let weight_base = builder.rig.add_weights(&[0.0, 0.0]);
    let times: Vec<f32> = (0..=8).map(|k| k as f32).collect();
    let weights = [
        [0.0, 0.0],
        [1.0, 0.0],
        [0.0, 1.0],
        [0.5, 0.5],
        [1.0, 0.0],
        [0.0, 0.0],
        [0.0, 1.0],
        [1.0, 1.0],
        [0.0, 0.0],
    ];
    builder.rig.channels.push(Channel {
        node,
        target: ChannelTarget::MorphWeights {
            base: weight_base as usize,
            count: 2,
        },
        keys: keys(&times, &weights, Interpolation::Linear),
    });
    builder.rig.channels.push(Channel {
        node,
        target: ChannelTarget::EulerDegrees,
        keys: keys(
            &[0.0, DURATION],
            &[[0.0, 0.0, 0.0], [0.0, 180.0, 0.0]],
            Interpolation::Linear,
        ),
    });
    let mut mesh = shape_mesh("morphing sphere", sphere, material, slot);
    mesh.morph_targets = morph_targets;
    mesh.weight_base = weight_base;
    builder
        .add_mesh(mesh, source)
        .expect("procedural meshes are consistent");
}

/// A deterministic value in [0, 1) for `index` (integer hash, no RNG state).
fn hash01(index: u32, salt: u32) -> f32 {
    let mut x = index.wrapping_mul(0x9E37_79B9) ^ salt.wrapping_mul(0x85EB_CA6B);
    x ^= x >> 16;
    x = x.wrapping_mul(0x7FEB_352D);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846C_A68B);
    x ^= x >> 16;
    (x >> 8) as f32 / (1u32 << 24) as f32
}

fn add_shattering_mesh(builder: &mut SceneBuilder, source: &Path) {
    let material = builder.add_material(Material {
        specular: [0.2; 3],
        shininess: 20.0,
        ..Material::diffuse("shattering mesh", [0.8, 0.78, 0.7])
    });
    let node = builder.rig.add_node(RigNode {
        translation: SHATTER_CENTRE,
        ..RigNode::identity(None)
    });
    // A lumpy ball, unwelded so that every triangle can move on its own palette slot.
    let ball = uv_sphere(1.0, 64, 34);
    let lumpy: Vec<Vec3> = ball
        .positions
        .iter()
        .map(|&p| {
            let p = Vec3::from(p);
            p * (1.0
                + 0.1 * (5.0 * p.y).sin() * (3.0 * p.z.atan2(p.x)).cos()
                + 0.05 * (7.0 * p.x).sin())
        })
        .collect();
    // Mesh-space point where the projectile (coming along +x) touches the mesh.
    let impact = Vec3::new(-1.1, 0.0, 0.0);
    let mut positions = Vec::with_capacity(ball.triangles.len() * 3);
    let mut normals = Vec::with_capacity(ball.triangles.len() * 3);
    let mut joints = Vec::with_capacity(ball.triangles.len() * 3);
    let mut triangles = Vec::with_capacity(ball.triangles.len());
    for (index, triangle) in ball.triangles.iter().enumerate() {
        let corners = triangle.map(|i| lumpy[i as usize]);
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        let face_normal = (corners[1] - corners[0])
            .cross(corners[2] - corners[0])
            .normalize_or_zero();
        let seed = index as u32;
        let outward = (centroid - impact).normalize_or_zero();
        let spin_axis = Vec3::new(
            hash01(seed, 1) - 0.5,
            hash01(seed, 2) - 0.5,
            hash01(seed, 3) - 0.5,
        )
        .try_normalize()
        .unwrap_or(Vec3::Y);
        let slot = builder.rig.add_palette(PaletteSource::Fragment {
            node,
            fragment: Fragment {
                centroid,
                velocity: outward * (1.5 + 2.5 * hash01(seed, 4))
                    + Vec3::new(2.0, 1.5 + 2.0 * hash01(seed, 5), 0.0),
                spin_axis,
                spin_rate: 3.0 + 12.0 * hash01(seed, 6),
                // The crack spreads from the impact point at about 7 units/s.
                release_time: IMPACT_TIME + 0.15 * (centroid - impact).length(),
                gravity: 9.81,
                floor_height: 0.02,
            },
        });
        let first = positions.len() as u32;
        for corner in corners {
            positions.push(corner.to_array());
            normals.push(face_normal.to_array());
            joints.push([slot, 0, 0, 0]);
        }
        triangles.push([first, first + 1, first + 2]);
    }
    let vertex_count = positions.len();
    builder
        .add_mesh(
            MeshData {
                name: "shattering mesh".into(),
                positions,
                normals: Some(normals),
                uvs: None,
                materials: vec![material; triangles.len()],
                triangles,
                binding: Binding::PerVertex {
                    joints,
                    weights: vec![[1.0, 0.0, 0.0, 0.0]; vertex_count],
                },
                morph_targets: Vec::new(),
                weight_base: 0,
            },
            source,
        )
        .expect("procedural meshes are consistent");

    let projectile_material = builder.add_material(Material {
        mirror: [0.5, 0.3, 0.3],
        specular: [0.9; 3],
        shininess: 120.0,
        ..Material::diffuse("projectile", [0.5, 0.08, 0.05])
    });
    let (projectile, slot) = add_node(builder, Vec3::ZERO, Vec3::ZERO);
    let radius = 0.35;
    let contact = SHATTER_CENTRE + impact - Vec3::new(radius, 0.0, 0.0);
    builder.rig.channels.push(Channel {
        node: projectile,
        target: ChannelTarget::Translation,
        keys: keys(
            &[0.0, IMPACT_TIME, IMPACT_TIME + 1.0, DURATION],
            &[
                (contact - Vec3::new(2.0, 0.0, 0.0)).to_array(),
                contact.to_array(),
                (SHATTER_CENTRE + Vec3::new(0.8, radius - SHATTER_CENTRE.y, 0.6)).to_array(),
                (SHATTER_CENTRE + Vec3::new(1.6, radius - SHATTER_CENTRE.y, 1.5)).to_array(),
            ],
            Interpolation::Linear,
        ),
    });
    add_shape(
        builder,
        source,
        "projectile",
        uv_sphere(radius, 24, 12),
        projectile_material,
        slot,
    );
}

fn add_lights_and_camera(builder: &mut SceneBuilder) {
    builder.rig.lights.push(LightSource::Keyed {
        name: "ceiling point light".into(),
        kind: LightKind::Point,
        position: Keyframes::constant(&[0.0, ROOM_HEIGHT - 0.6, 0.0]),
        direction: Keyframes::constant(&[0.0, -1.0, 0.0]),
        color: Keyframes::constant(&[1.0, 0.97, 0.9]),
        intensity: Keyframes::constant(&[40.0]),
        range: None,
    });
    let spot_position = Vec3::new(-4.0, ROOM_HEIGHT - 0.5, 3.0);
    let aim = |target: Vec3| (target - spot_position).normalize().to_array();
    builder.rig.lights.push(LightSource::Keyed {
        name: "sweeping spotlight".into(),
        kind: LightKind::Spot {
            inner_cone: 15f32.to_radians(),
            outer_cone: 25f32.to_radians(),
        },
        position: Keyframes::constant(&spot_position.to_array()),
        direction: keys(
            &[0.0, 4.0, DURATION],
            &[
                aim(SHATTER_CENTRE),
                aim(Vec3::new(0.0, 0.5, 0.0)),
                aim(Vec3::new(2.5, 1.3, -3.0)),
            ],
            Interpolation::Linear,
        ),
        color: Keyframes::constant(&[1.0, 0.85, 0.6]),
        intensity: Keyframes::constant(&[80.0]),
        range: Some(20.0),
    });
    builder.rig.cameras.push(camera_source_keyed(
        keys(
            &[0.0, DURATION],
            &[[0.0, 3.2, 5.6], [1.5, 3.0, 5.4]],
            Interpolation::Linear,
        ),
        Keyframes::constant(&[0.0, 1.2, -1.5]),
        60.0,
    ));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::closest_hit;

    #[test]
    fn builtin_scene_has_the_documented_counts() {
        let scene = Scene::builtin();
        assert_eq!(scene.triangle_count(), 15_452);
        assert_eq!(scene.geometry.valid_triangle_count(), 15_452);
        assert!(scene.warnings.is_empty());
        assert_eq!(scene.light_count(), 2);
        assert_eq!(scene.time_range, (0.0, DURATION));
        assert_eq!(scene.frame_count(), 241);
        let names: Vec<&str> = scene
            .geometry
            .meshes
            .iter()
            .map(|m| m.name.as_str())
            .collect();
        assert_eq!(names[0], "floor");
        assert_eq!(names[8], "shattering mesh");
        // The fracture mesh's triangles each have their own palette slot.
        assert_eq!(scene.palette_len(), 5 + 3 + 4224 + 1);
        assert_eq!(scene.morph_weight_count(), 2);
    }

    #[test]
    fn builtin_scene_is_deterministic_and_moves() {
        let (a, b) = (Scene::builtin(), Scene::builtin());
        assert_eq!(a.world_triangles(4.0), b.world_triangles(4.0));
        let before = a.world_triangles(0.0);
        let after = a.world_triangles(6.0);
        let moved = before.iter().zip(&after).filter(|(p, q)| p != q).count();
        assert!(moved > 8000, "only {moved} triangles moved");
        // The room does not move.
        assert_eq!(before[..5 * 1152], after[..5 * 1152]);
    }

    #[test]
    fn fragments_stay_together_before_impact_and_scatter_after() {
        let scene = Scene::builtin();
        let range = scene.geometry.meshes[8].clone();
        let ids =
            range.first_triangle as usize..(range.first_triangle + range.triangle_count) as usize;
        let spread = |time: f32| {
            let triangles = scene.world_triangles(time);
            let centroids: Vec<Vec3> = triangles[ids.clone()]
                .iter()
                .map(|t| (t[0] + t[1] + t[2]) / 3.0)
                .collect();
            let mean = centroids.iter().sum::<Vec3>() / centroids.len() as f32;
            centroids
                .iter()
                .map(|c| (*c - mean).length())
                .fold(0.0f32, f32::max)
        };
        assert!(spread(2.9) < 1.5);
        assert!(spread(5.0) > 3.0);
        // Resting fragments stay inside the room, above the floor.
        for corner in scene.world_triangles(DURATION)[ids].iter().flatten() {
            assert!(corner.y > -0.5 && corner.x.abs() < ROOM_HALF + 3.0);
        }
    }

    #[test]
    fn morph_weights_and_lights_follow_their_keys() {
        let scene = Scene::builtin();
        let frame = scene.frame_inputs(1.5);
        assert_eq!(frame.morph_weights, vec![0.5, 0.5]);
        assert_eq!(frame.lights.len(), 2);
        assert!((frame.lights[1].direction.length() - 1.0).abs() < 1e-5);
        let camera = frame.camera;
        assert!(camera.problem().is_none());
        // The camera sees the floor: the centre ray hits something.
        let (origin, direction) = camera.ray(camera.width / 2, camera.height / 2);
        assert!(closest_hit(&scene.world_triangles(1.5), origin, direction, 1e-4).is_some());
    }

    #[test]
    fn hash_is_deterministic_and_in_range() {
        assert_eq!(hash01(7, 3), hash01(7, 3));
        assert_ne!(hash01(7, 3), hash01(8, 3));
        assert!((0..1000).all(|i| (0.0..1.0).contains(&hash01(i, 9))));
    }
}
