//! Per-frame GPU deformation and triangle setup against the CPU references.

mod common;

use common::gpu;
use glam::Vec3;
use gridrt::internals::frame_setup::{cpu, FrameSetup};
use gridrt::scene::{deform_vertices, Scene};

fn close(a: f32, b: f32, tolerance: f32) -> bool {
    (a - b).abs() <= tolerance * (1.0 + a.abs().max(b.abs()))
}

/// Runs the GPU setup for `scene` at `time` on `setup` and compares every output.
fn check_frame(setup: &mut FrameSetup, scene: &Scene, time: f32) {
    let gpu = gpu();
    let geometry = scene.geometry_at(time);
    let inputs = scene.frame_inputs(time);
    setup
        .upload_geometry(gpu, &geometry, &scene.materials)
        .unwrap();
    setup.upload_frame(gpu, &inputs).unwrap();
    let mut encoder = gpu.encoder("setup");
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        setup.record(gpu, &mut pass).unwrap();
    }
    gpu.submit_and_wait(encoder).unwrap();

    let n = geometry.vertices.len();
    let want = deform_vertices(&geometry, &inputs);
    let positions: Vec<[f32; 4]> = gpu.read_buffer(setup.positions(), n).unwrap();
    let normals: Vec<[f32; 4]> = gpu.read_buffer(setup.normals(), n).unwrap();
    for i in 0..n {
        for axis in 0..3 {
            assert!(
                close(positions[i][axis], want.positions[i][axis], 1e-5),
                "{}: vertex {i} position {:?} vs CPU {:?}",
                scene.source.display(),
                positions[i],
                want.positions[i]
            );
            assert!(
                (normals[i][axis] - want.normals[i][axis]).abs() < 1e-4,
                "vertex {i} normal {:?} vs CPU {:?}",
                normals[i],
                want.normals[i]
            );
        }
    }

    // Triangle setup is checked on the GPU's own positions, so it must match closely.
    let world: Vec<Vec3> = positions
        .iter()
        .map(|p| Vec3::new(p[0], p[1], p[2]))
        .collect();
    let sidedness: Vec<bool> = scene.materials.iter().map(|m| m.double_sided).collect();
    let reference = cpu::setup_triangles(&world, &geometry.triangles, &sidedness);
    let t = geometry.triangles.len();
    let flags: Vec<u32> = gpu.read_buffer(setup.triangle_flags(), t).unwrap();
    assert_eq!(flags, reference.flags, "triangle flags");
    let corners: Vec<[f32; 4]> = gpu.read_buffer(setup.triangle_vertices(), 3 * t).unwrap();
    for (i, c) in reference.corners.iter().enumerate() {
        for k in 0..3 {
            assert_eq!(
                Vec3::from_slice(&corners[3 * i + k][..3]),
                c[k],
                "triangle {i} corner {k}"
            );
        }
    }
    assert_eq!(
        setup.read_scene_bounds(gpu).unwrap(),
        reference.scene_bounds,
        "scene bounds"
    );
    let bounds: Vec<[f32; 4]> = gpu.read_buffer(setup.triangle_bounds(), 2 * t).unwrap();
    for (i, c) in reference.corners.iter().enumerate() {
        let lo = c[0].min(c[1]).min(c[2]);
        let hi = c[0].max(c[1]).max(c[2]);
        assert_eq!(
            Vec3::from_slice(&bounds[2 * i][..3]),
            lo,
            "triangle {i} min"
        );
        assert_eq!(
            Vec3::from_slice(&bounds[2 * i + 1][..3]),
            hi,
            "triangle {i} max"
        );
    }
}

#[test]
fn builtin_scene_frames_match_cpu() {
    let scene = Scene::builtin();
    let mut setup = FrameSetup::new(gpu()).unwrap();
    // Before, during and after the fracture, all through one setup whose buffers are reused.
    for time in [0.0, 2.9, 3.4, 5.0, 7.9] {
        check_frame(&mut setup, &scene, time);
    }
}

#[test]
fn skinned_gltf_and_obj_sequence_match_cpu() {
    let mut setup = FrameSetup::new(gpu()).unwrap();
    let root = env!("CARGO_MANIFEST_DIR");
    let skinned = Scene::load(format!("{root}/assets/gltf/animated.gltf")).unwrap();
    for time in [0.0, 0.3, 0.75, 1.0] {
        check_frame(&mut setup, &skinned, time);
    }
    let obj = Scene::load(format!("{root}/assets/obj/shapes.obj")).unwrap();
    check_frame(&mut setup, &obj, 0.0);
    // Back to a bigger scene: the buffers grow and rebind.
    check_frame(&mut setup, &Scene::builtin(), 1.0);
}

#[test]
fn invalid_triangles_are_flagged_and_an_empty_scene_has_infinite_bounds() {
    use gridrt::scene::{Camera, DeformVertex, FrameInputs, Geometry, Material, Triangle};
    let gpu = gpu();
    let vertex = |position: [f32; 3]| DeformVertex {
        position,
        morph_base: 0,
        normal: [0.0; 3],
        morph_count: 0,
        uv: [0.0; 2],
        weight_base: 0,
        _padding: 0,
        joints: [0; 4],
        weights: [1.0, 0.0, 0.0, 0.0],
    };
    let geometry = Geometry {
        vertices: vec![
            vertex([0.0; 3]),
            vertex([1.0, 0.0, 0.0]),
            vertex([0.0, 1.0, 0.0]),
        ],
        morph_deltas: Vec::new(),
        triangles: vec![
            // An index past the vertices, a material past the materials, zero area, and
            // the loaders' marker for a NaN triangle.
            Triangle {
                indices: [0, 1, 7],
                material: 0,
            },
            Triangle {
                indices: [0, 1, 2],
                material: 5,
            },
            Triangle {
                indices: [0, 0, 1],
                material: 0,
            },
            Triangle {
                indices: [0, 1, 2],
                material: Triangle::INVALID,
            },
        ],
        meshes: Vec::new(),
    };
    let materials = vec![Material::fallback()];
    let inputs = FrameInputs {
        time: 0.0,
        palette: vec![glam::Mat4::IDENTITY],
        morph_weights: Vec::new(),
        camera: Camera {
            eye: Vec3::Z,
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_degrees: 45.0,
            width: 4,
            height: 4,
        },
        lights: Vec::new(),
    };
    let mut setup = FrameSetup::new(gpu).unwrap();
    setup.upload_geometry(gpu, &geometry, &materials).unwrap();
    setup.upload_frame(gpu, &inputs).unwrap();
    let mut encoder = gpu.encoder("setup");
    {
        let mut pass = encoder.begin_compute_pass(&Default::default());
        setup.record(gpu, &mut pass).unwrap();
    }
    gpu.submit_and_wait(encoder).unwrap();
    let flags: Vec<u32> = gpu.read_buffer(setup.triangle_flags(), 4).unwrap();
    assert_eq!(flags, vec![0; 4], "no triangle can be hit");
    let (lo, hi) = setup.read_scene_bounds(gpu).unwrap();
    assert_eq!((lo, hi), (Vec3::INFINITY, Vec3::NEG_INFINITY));
    // Invalid triangles are written as the all-zero triangle, which no ray hits.
    let corners: Vec<[f32; 4]> = gpu.read_buffer(setup.triangle_vertices(), 12).unwrap();
    assert!(corners.iter().all(|c| c[..3] == [0.0; 3]), "{corners:?}");
    let bounds: Vec<[f32; 4]> = gpu.read_buffer(setup.triangle_bounds(), 8).unwrap();
    assert!(bounds.iter().all(|b| b[..3] == [0.0; 3]), "{bounds:?}");
}

#[test]
fn order_preserving_keys_round_trip() {
    let values = [-f32::MAX, -2.5, -0.0, 0.0, 1e-30, 3.0, f32::MAX];
    for pair in values.windows(2) {
        assert!(
            cpu::f32_to_key(pair[0]) <= cpu::f32_to_key(pair[1]),
            "{pair:?}"
        );
    }
    for v in values {
        assert_eq!(cpu::key_to_f32(cpu::f32_to_key(v)).to_bits(), v.to_bits());
    }
}
