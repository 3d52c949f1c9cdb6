//! Loader tests on the small assets in `assets/`, bad-input tests, and extended tests on
//! `../shared/scenes/` (skipped, with a message, when that folder is absent).

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::scene::{closest_hit, Scene, SceneError, SceneWarning};

fn asset(relative: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(relative)
}

#[path = "../../tests/common/scratch_dir.rs"]
mod scratch_dir;
use scratch_dir::ScratchDir;

fn close3(a: Vec3, b: [f32; 3]) -> bool {
    (a - Vec3::from(b)).abs().max_element() < 1e-5
}

#[test]
fn obj_faces_keep_file_order_and_fan_triangulate() {
    let scene = Scene::load(asset("obj/shapes.obj")).unwrap();
    assert_eq!(scene.triangle_count(), 8);
    let triangles = scene.world_triangles(0.0);
    // Quad 1 2 3 4 -> (1 2 3), (1 3 4).
    assert!(close3(triangles[0][2], [1.0, 1.0, 0.0]));
    assert!(close3(triangles[1][2], [0.0, 1.0, 0.0]));
    // Pentagon given as -5..-1 = vertices 5..9, fanned from vertex 5.
    assert!(close3(triangles[2][0], [2.0, 0.0, 0.0]));
    assert!(close3(triangles[4][1], [2.5, 2.0, 0.0]));
    assert!(close3(triangles[4][2], [1.5, 1.0, 0.0]));
    // f 9 8 1
    assert!(close3(triangles[5][0], [1.5, 1.0, 0.0]));
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let names: Vec<&str> = scene
        .geometry
        .meshes
        .iter()
        .map(|m| m.name.as_str())
        .collect();
    assert_eq!(names, ["quad", "pentagon", "pentagon", "veiled", "veiled"]);
}

#[test]
fn obj_materials_map_to_the_whitted_model() {
    let scene = Scene::load(asset("obj/shapes.obj")).unwrap();
    let material_of =
        |triangle: usize| &scene.materials[scene.geometry.triangles[triangle].material as usize];
    let mirror = material_of(0);
    assert_eq!(mirror.name, "mirror");
    assert_eq!(mirror.mirror, [0.9, 0.8, 0.7]);
    assert_eq!(mirror.shininess, 100.0);
    let glass = material_of(2);
    assert_eq!((glass.transmission, glass.ior), (1.0, 1.33));
    assert_eq!(material_of(5).emission, [4.0, 3.0, 2.0]);
    let veil = material_of(6);
    assert_eq!((veil.name.as_str(), veil.transmission), ("veil", 0.75));
    let textured = material_of(7);
    assert_eq!(textured.name, "textured");
    let texture = textured.texture.as_ref().unwrap();
    assert_eq!((texture.width, texture.height), (2, 2));
    assert_eq!(&texture.rgba8[4..8], &[255, 255, 255, 255]);
    assert!(texture.path.as_ref().unwrap().ends_with("checker.png"));
    // OBJ v is flipped so that v = 0 is the top row: vt 0 0 -> uv (0, 1).
    let first = scene.geometry.triangles[0].indices[0] as usize;
    assert_eq!(scene.geometry.vertices[first].uv, [0.0, 1.0]);
    assert_eq!(scene.geometry.vertices[first].normal, [0.0, 0.0, 1.0]);
}

#[test]
fn obj_scene_gets_a_framing_camera_and_headlight() {
    let scene = Scene::load(asset("obj/shapes.obj")).unwrap();
    assert_eq!(scene.camera_count(), 1);
    assert_eq!(scene.light_count(), 1);
    let frame = scene.frame_inputs(0.0);
    let camera = frame.camera;
    let (origin, direction) = camera.ray(camera.width / 2, camera.height / 2);
    assert!(closest_hit(&scene.world_triangles(0.0), origin, direction, 0.0).is_some());
    assert_eq!(frame.lights[0].position, camera.eye);
    let info = scene.info();
    assert_eq!(info.triangles, 8);
    assert!(info.to_string().contains("triangles:  8"));
}

#[test]
fn obj_sequence_reports_geometry_changes() {
    let scene = Scene::load(asset("obj/frames/frame_%03d.obj")).unwrap();
    assert_eq!(scene.frame_rate, 30.0);
    assert_eq!(scene.frame_count(), 3);
    let (t0, t1, t2) = (
        scene.frame_time(0),
        scene.frame_time(1),
        scene.frame_time(2),
    );
    assert_ne!(scene.geometry_key(t0), scene.geometry_key(t1));
    assert_eq!(scene.geometry_key(t1), scene.geometry_key(t1 + 0.01));
    assert_eq!(scene.geometry_at(t0).triangles.len(), 1);
    assert_eq!(scene.geometry_at(t1).triangles.len(), 2);
    assert_eq!(scene.world_triangles(t1).len(), 2);
    let moved = scene.world_triangles(t2);
    assert!(close3(moved[0][2], [0.0, 2.0, 0.0]));
    // Times past the end hold the last frame.
    assert_eq!(scene.geometry_key(100.0), scene.geometry_key(t2));
}

#[test]
fn missing_file_is_an_io_error_naming_it() {
    let error = Scene::load(asset("obj/no_such_file.obj")).unwrap_err();
    assert!(matches!(error, SceneError::Io { .. }), "{error}");
    assert!(error.to_string().contains("no_such_file.obj"));
    let error = Scene::load(asset("obj/no_such_file.fbx")).unwrap_err();
    assert!(matches!(error, SceneError::UnknownFormat { .. }), "{error}");
    let error = Scene::load(asset("obj/none/f_%02d.obj")).unwrap_err();
    assert!(error.to_string().contains("f_01.obj"), "{error}");
}

#[test]
fn obj_parse_errors_name_file_and_line() {
    let error = Scene::load(asset("bad/bad_face.obj")).unwrap_err();
    let SceneError::Parse { at, reason } = &error else {
        panic!("expected a parse error, got {error}");
    };
    assert!(at.path.ends_with("bad_face.obj"));
    assert_eq!(at.line, Some(6), "{reason}");
    assert!(error.to_string().contains("bad_face.obj:6"), "{error}");
}

#[test]
fn mtl_parse_errors_name_the_library_and_line() {
    let error = Scene::load(asset("bad/bad_material.obj")).unwrap_err();
    let SceneError::InReference {
        at,
        reference,
        source,
        ..
    } = &error
    else {
        panic!("expected an error in the referenced library, got {error}");
    };
    assert!(at.path.ends_with("bad_material.obj"), "{error}");
    assert_eq!(at.line, Some(2), "the mtllib line: {error}");
    assert_eq!(reference, "bad_material.mtl");
    let SceneError::Parse { at, .. } = source.as_ref() else {
        panic!("expected a parse error in the library, got {source}");
    };
    assert!(at.path.ends_with("bad_material.mtl"));
    assert_eq!(at.line, Some(3));
}

#[test]
fn missing_material_library_is_a_warning() {
    let scene = Scene::load(asset("bad/missing_library.obj")).unwrap();
    assert!(matches!(
        scene.warnings[..],
        [SceneWarning::MaterialLibrary { .. }]
    ));
    assert_eq!(scene.materials[0].name, "default");
}

#[test]
fn non_finite_vertices_are_skipped_counted_and_keep_ids() {
    let scene = Scene::load(asset("bad/non_finite.obj")).unwrap();
    assert_eq!(scene.triangle_count(), 4);
    let valid: Vec<bool> = scene
        .geometry
        .triangles
        .iter()
        .map(|t| t.is_valid())
        .collect();
    assert_eq!(valid, [true, false, false, true]);
    assert_eq!(
        scene.warnings,
        [SceneWarning::NonFiniteTriangles {
            path: asset("bad/non_finite.obj"),
            count: 2,
            first_triangle: 1
        }]
    );
    // Triangle 3 keeps id 3, and rays only ever hit valid triangles.
    let triangles = scene.world_triangles(0.0);
    let hit = closest_hit(&triangles, Vec3::new(0.2, 0.2, 1.0), Vec3::NEG_Z, 0.0).unwrap();
    assert!(hit.triangle == 0 || hit.triangle == 3);
    assert!(triangles.iter().flatten().all(|c| c.is_finite()));
}

#[test]
fn zero_area_triangles_keep_their_ids_and_are_never_hit() {
    let scene = Scene::load(asset("bad/zero_area.obj")).unwrap();
    assert_eq!(scene.triangle_count(), 3);
    assert!(scene.geometry.triangles.iter().all(|t| t.is_valid()));
    let triangles = scene.world_triangles(0.0);
    // A ray down the degenerate triangle's line hits nothing there, and the one behind it
    // keeps id 2.
    assert_eq!(
        closest_hit(&triangles[1..2], Vec3::new(-1.0, 0.0, 0.0), Vec3::X, 0.0),
        None
    );
    let hit = closest_hit(&triangles, Vec3::new(0.2, 0.2, -0.5), Vec3::NEG_Z, 0.0).unwrap();
    assert_eq!(hit.triangle, 2);
}

#[test]
fn empty_scene_is_a_typed_error() {
    let error = Scene::load(asset("bad/empty.obj")).unwrap_err();
    assert!(matches!(error, SceneError::EmptyScene { .. }), "{error}");
}

fn corner(scene: &Scene, time: f32, triangle: usize, corner: usize) -> Vec3 {
    scene.world_triangles(time)[triangle][corner]
}

#[test]
fn gltf_rigid_node_animation_samples_linear_step_and_cubic_spline() {
    let scene = Scene::load(asset("gltf/animated.gltf")).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    assert_eq!(scene.triangle_count(), 3);
    assert_eq!(scene.clip_names, ["clip", "other"]);
    assert_eq!(scene.time_range, (0.0, 2.0));
    // t = 1: translation (1,2,3) (LINEAR), rotation 90° about z (STEP, key 1), scale 2
    // (CUBICSPLINE, zero tangents, s = 0.5), under root translation (0,0,-5).
    assert!(close3(corner(&scene, 1.0, 0, 0), [1.0, 2.0, -2.0]));
    assert!(close3(corner(&scene, 1.0, 0, 1), [1.0, 4.0, -2.0]));
    // t = 0.5: translation (0.5,1,1.5), rotation identity (STEP, key 0), scale
    // 1·h00(0.25) + 3·h01(0.25) = 0.84375 + 3·0.15625 = 1.3125.
    assert!(close3(corner(&scene, 0.5, 0, 1), [1.8125, 1.0, -3.5]));
}

#[test]
fn gltf_morph_weights_are_animated() {
    let scene = Scene::load(asset("gltf/animated.gltf")).unwrap();
    let frame = scene.frame_inputs(1.0);
    assert_eq!(frame.morph_weights, [0.5, 0.25]);
    // (0,0,0) + 0.5·(0,0,1) + 0.25·(1,0,0), then root (0,0,-5).
    assert!(close3(corner(&scene, 1.0, 1, 0), [0.25, 0.0, -4.5]));
    assert!(close3(corner(&scene, 1.0, 1, 1), [1.0, 0.0, -4.5]));
    assert!(close3(corner(&scene, 0.0, 1, 1), [1.0, 0.0, -5.0]));
}

#[test]
fn gltf_skinning_ignores_the_mesh_node_and_follows_joints() {
    let scene = Scene::load(asset("gltf/animated.gltf")).unwrap();
    // Bind pose at t = 0 (the node's own translation of 100 is ignored).
    assert!(close3(corner(&scene, 0.0, 2, 2), [0.0, 2.0, -5.0]));
    // t = 2: joint_b turned 90° about z around (0,1,-5): (0,2,-5) -> (-1,1,-5); the half/half
    // vertex (1,1,-5) -> 0.5·(1,1,-5) + 0.5·(0,2,-5).
    assert!(close3(corner(&scene, 2.0, 2, 0), [0.0, 1.0, -5.0]));
    assert!(close3(corner(&scene, 2.0, 2, 1), [0.5, 1.5, -5.0]));
    assert!(close3(corner(&scene, 2.0, 2, 2), [-1.0, 1.0, -5.0]));
    // t = 1: slerp halfway, 45°.
    let h = std::f32::consts::FRAC_1_SQRT_2;
    assert!(close3(corner(&scene, 1.0, 2, 2), [-h, 1.0 + h, -5.0]));
}

#[test]
fn gltf_camera_light_and_materials_are_mapped() {
    let scene = Scene::load(asset("gltf/animated.gltf")).unwrap();
    let frame = scene.frame_inputs(0.0);
    let camera = frame.camera;
    assert!(close3(camera.eye, [0.0, 0.0, 5.0]));
    assert!(close3(camera.target, [0.0, 0.0, 4.0]));
    assert!((camera.fov_y_degrees - 0.8f32.to_degrees()).abs() < 1e-4);
    assert_eq!((camera.width, camera.height), (1440, 720));
    assert_eq!(frame.lights.len(), 1);
    let lamp = &frame.lights[0];
    assert!(close3(lamp.position, [0.0, 3.0, -5.0]));
    assert!(close3(lamp.direction, [0.0, -1.0, 0.0]));
    assert_eq!(
        lamp.kind,
        crate::scene::LightKind::Spot {
            inner_cone: 0.2,
            outer_cone: 0.6
        }
    );
    assert_eq!((lamp.intensity, lamp.range), (50.0, Some(20.0)));
    let material = |t: usize| &scene.materials[scene.geometry.triangles[t].material as usize];
    assert_eq!(material(0).name, "chrome");
    assert_eq!(material(0).mirror, [0.9, 0.8, 0.7]);
    assert_eq!(
        (
            material(1).transmission,
            material(1).ior,
            material(1).double_sided
        ),
        (0.9, 1.45, true)
    );
    assert_eq!(material(1).mirror, [0.0; 3]);
    assert_eq!(material(2).emission, [4.0, 2.0, 1.0]);
    let texture = material(2).texture.as_ref().unwrap();
    assert_eq!(
        (texture.width, texture.height, texture.path.clone()),
        (2, 2, None)
    );
    assert_eq!(&texture.rgba8[0..4], &[255, 0, 0, 255]);
}

#[test]
fn gltf_unsupported_required_extension_is_named() {
    let error = Scene::load(asset("bad/draco_required.gltf")).unwrap_err();
    assert!(
        matches!(error, SceneError::UnsupportedGltf { .. }),
        "{error}"
    );
    assert!(
        error.to_string().contains("KHR_draco_mesh_compression"),
        "{error}"
    );
}

#[test]
fn gltf_non_triangle_mode_is_named() {
    let error = Scene::load(asset("bad/lines.gltf")).unwrap_err();
    assert!(
        matches!(error, SceneError::UnsupportedGltf { .. }),
        "{error}"
    );
    assert!(error.to_string().contains("Lines"), "{error}");
}

#[test]
fn gltf_json_errors_name_line_and_column() {
    let error = Scene::load(asset("bad/broken.gltf")).unwrap_err();
    let SceneError::Parse { at, .. } = &error else {
        panic!("expected a parse error, got {error}");
    };
    assert_eq!(at.line, Some(4), "{error}");
    assert!(at.column.is_some());
}

/// `../shared/scenes/<relative>`, or `None` (after saying why) when the folder is absent.
fn shared(relative: &str) -> Option<PathBuf> {
    let folder = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes");
    if !folder.is_dir() {
        eprintln!("skipped: {} is absent", folder.display());
        return None;
    }
    Some(folder.join(relative))
}

/// Loads a shared scene, checks its triangle count (from shared/scenes/README.md) and that
/// every frame's triangles are finite at the start, middle and end.
fn check_shared(relative: &str, triangles: usize) -> Option<Scene> {
    let path = shared(relative)?;
    let scene = Scene::load(&path).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.triangle_count(), triangles, "{relative}");
    let (start, end) = scene.time_range;
    for time in [start, (start + end) / 2.0, end] {
        let world = scene.world_triangles(time);
        let finite = world.iter().flatten().all(|c| c.is_finite());
        assert!(finite, "{relative} has non-finite vertices at t = {time}");
    }
    for warning in &scene.warnings {
        eprintln!("{relative}: {warning}");
    }
    Some(scene)
}

#[test]
fn shared_obj_scenes_load_with_readme_counts() {
    check_shared("bunny/bunny.obj", 69_451);
    check_shared("dragon/dragon_11k.obj", 11_102);
    check_shared("cornell/CornellBox-Original.obj", 36);
    if let Some(scene) = check_shared("cornell/CornellBox-Sphere.obj", 2_188) {
        let by_name = |name: &str| {
            scene
                .materials
                .iter()
                .find(|m| m.name == name)
                .unwrap()
                .clone()
        };
        assert!(by_name("leftSphere").mirror.iter().all(|&c| c > 0.0));
        assert_eq!(by_name("rightSphere").ior, 2.5);
        assert!(by_name("rightSphere").transmission > 0.0);
        assert!(by_name("light").emission.iter().any(|&c| c > 0.0));
    }
    check_shared("cornell/CornellBox-Water.obj", 7_088);
    if let Some(scene) = check_shared("sibenik/sibenik.obj", 73_564) {
        let textured = scene
            .materials
            .iter()
            .filter(|m| m.texture.is_some())
            .count();
        assert!(textured >= 3, "only {textured} textured materials");
        assert!(scene.materials.iter().any(|m| m.transmission > 0.0));
    }
}

#[test]
fn shared_gltf_scenes_load_with_readme_counts() {
    if let Some(scene) = check_shared("gltf/CesiumMan.glb", 4_672) {
        assert!(scene.time_range.1 > scene.time_range.0);
        assert!(scene.materials.iter().any(|m| m.texture.is_some()));
        // Skinned: the pose changes over time.
        assert_ne!(
            scene.world_triangles(0.0),
            scene.world_triangles(scene.time_range.1 / 2.0)
        );
    }
    if let Some(scene) = check_shared("gltf/Fox.glb", 576) {
        assert_eq!(scene.clip_names.len(), 3);
    }
    check_shared("gltf/SimpleSkin.gltf", 8);
    check_shared("gltf/BrainStem.glb", 61_666);
    if let Some(scene) = check_shared("gltf/CornellBox.glb", 36) {
        assert!(scene
            .materials
            .iter()
            .any(|m| m.emission.iter().any(|&c| c > 1.0)));
    }
}

#[test]
fn toml_example_composes_objects_in_file_order_with_sequences_last() {
    let scene = Scene::load(asset("scenes/example.toml")).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let names: Vec<&str> = scene
        .geometry
        .meshes
        .iter()
        .map(|m| m.name.as_str())
        .collect();
    assert_eq!(names[0], "floor");
    assert_eq!(names.last(), Some(&"frame_000.obj"), "{names:?}");
    // floor 4x4x2 = 32, shapes.obj 8, box 12, animated.gltf 3, sphere 16·14 = 224, sequence 1.
    let firsts: Vec<u32> = scene
        .geometry
        .meshes
        .iter()
        .map(|m| m.first_triangle)
        .collect();
    assert_eq!(firsts[1], 32);
    assert_eq!(scene.triangle_count(), 32 + 8 + 12 + 3 + 224 + 1);
    assert_eq!((scene.time_range, scene.frame_rate), ((0.0, 4.0), 24.0));
    // Sequence at 2 fps: frame 1 (2 triangles) from t = 0.5.
    assert_eq!(
        scene.geometry_at(0.6).triangles.len(),
        32 + 8 + 12 + 3 + 224 + 2
    );
    assert_ne!(scene.geometry_key(0.0), scene.geometry_key(0.6));
    // The TOML camera wins over the glTF one.
    let frame = scene.frame_inputs(2.0);
    assert!(close3(frame.camera.eye, [1.5, 2.0, 7.5]));
    assert_eq!((frame.camera.width, frame.camera.height), (640, 360));
    // Two TOML lights plus the glTF lamp.
    assert_eq!(frame.lights.len(), 3);
    let sweep = frame.lights.iter().find(|l| l.name == "sweep").unwrap();
    assert!(close3(
        sweep.direction,
        Vec3::new(0.7, -1.0, -0.4).normalize().to_array()
    ));
    // Material overrides and named materials.
    let material = |t: usize| &scene.materials[scene.geometry.triangles[t].material as usize];
    assert_eq!(material(0).name, "floor");
    assert!(material(0).texture.is_some());
    assert_eq!(material(0).mirror, [0.3; 3]);
    assert_eq!(material(40).name, "gold");
}

#[test]
fn toml_transforms_compose_and_animate() {
    let scene = Scene::load(asset("scenes/example.toml")).unwrap();
    // Box (ids 40..52) spins 360° over 4 s about y around (2, 0.5, 0): at t = 1 it has
    // turned 90°, so the corner at local (+0.5, ., +0.5) is at local (+0.5, ., -0.5) rotated.
    let box_corners = |time: f32| -> Vec<Vec3> {
        scene.world_triangles(time)[40..52]
            .iter()
            .flatten()
            .copied()
            .collect()
    };
    let centre = |corners: &[Vec3]| corners.iter().sum::<Vec3>() / corners.len() as f32;
    assert!(close3(centre(&box_corners(1.0)), [2.0, 0.5, 0.0]));
    assert_ne!(box_corners(0.0), box_corners(1.0));
    let mut at_zero: Vec<[i32; 3]> = box_corners(0.0)
        .iter()
        .map(|c| (*c * 1000.0).round().as_ivec3().to_array())
        .collect();
    let mut at_one: Vec<[i32; 3]> = box_corners(1.0)
        .iter()
        .map(|c| (*c * 1000.0).round().as_ivec3().to_array())
        .collect();
    at_zero.sort();
    at_zero.dedup();
    at_one.sort();
    at_one.dedup();
    assert_eq!(
        at_zero, at_one,
        "a quarter turn maps the box's corners onto themselves"
    );
    // The glTF rig (ids 52..55) sits under its object's transform: translate (0,0,3), scale
    // 0.5. Its mover triangle's first corner at t = 1 is (1,2,-2) in file space.
    assert!(close3(scene.world_triangles(1.0)[52][0], [0.5, 1.0, 2.0]));
    // The ball rises linearly to y = 2 at t = 2.
    let ball = &scene.world_triangles(2.0)[55..55 + 224];
    let top = ball.iter().flatten().map(|c| c.y).fold(f32::MIN, f32::max);
    assert!((top - 2.7).abs() < 1e-3);
}

#[test]
fn toml_errors_carry_line_numbers() {
    let error = Scene::load(asset("bad/unknown_key.toml")).unwrap_err();
    let SceneError::Parse { at, reason } = &error else {
        panic!("expected a parse error, got {error}");
    };
    assert_eq!(at.line, Some(6), "{reason}");
    assert!(reason.contains("colour"), "{reason}");
    for (file, line) in [
        ("bad/two_sources.toml", 3),
        ("bad/unknown_material.toml", 1),
        ("bad/decreasing_keys.toml", 1),
    ] {
        let error = Scene::load(asset(file)).unwrap_err();
        let SceneError::Invalid { at, .. } = &error else {
            panic!("expected an invalid-value error for {file}, got {error}");
        };
        assert_eq!(at.line, Some(line), "{file}: {error}");
    }
    let error = Scene::load(asset("bad/lights_only.toml")).unwrap_err();
    assert!(matches!(error, SceneError::EmptyScene { .. }), "{error}");
}

#[test]
fn gltf_sparse_accessors_are_read_and_non_finite_vertices_keep_their_slot() {
    let scene = Scene::load(asset("gltf/sparse.gltf")).unwrap();
    assert_eq!(scene.triangle_count(), 2);
    let triangles = scene.world_triangles(0.0);
    assert!(close3(triangles[0][1], [1.0, 0.0, 0.0]));
    assert!(close3(triangles[0][2], [0.0, 1.0, 0.0]));
    assert!(scene.geometry.triangles[0].is_valid());
    assert!(!scene.geometry.triangles[1].is_valid());
    assert!(matches!(
        scene.warnings[..],
        [SceneWarning::NonFiniteTriangles {
            count: 1,
            first_triangle: 1,
            ..
        }]
    ));
}

#[test]
fn gltf_missing_external_buffer_names_the_gltf_and_the_buffer_file() {
    let error = Scene::load(asset("bad/missing_buffer.gltf")).unwrap_err();
    let SceneError::MissingReference {
        at,
        what,
        reference,
        resolved,
        source,
    } = &error
    else {
        panic!("expected a missing-reference error, got {error}");
    };
    assert!(at.path.ends_with("missing_buffer.gltf"), "{error}");
    assert_eq!(&**what, "buffer 0");
    assert_eq!(&**reference, "missing.bin");
    assert!(
        resolved.is_absolute() && resolved.ends_with("bad/missing.bin"),
        "{error}"
    );
    assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
    let message = error.to_string();
    assert!(
        message.contains("missing_buffer.gltf: buffer 0 references \"missing.bin\" ("),
        "{message}"
    );
}

/// Wraps glTF JSON in a GLB container (header + JSON chunk, no BIN chunk).
fn glb_from_json(json: &[u8]) -> Vec<u8> {
    let mut chunk = json.to_vec();
    while chunk.len() % 4 != 0 {
        chunk.push(b' ');
    }
    let total = 12 + 8 + chunk.len();
    let mut glb = Vec::with_capacity(total);
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&(total as u32).to_le_bytes());
    glb.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
    glb.extend_from_slice(b"JSON");
    glb.extend_from_slice(&chunk);
    glb
}

#[test]
fn garbage_and_truncated_inputs_are_errors_not_panics() {
    let folder = ScratchDir::new("scene-garbage");
    let gltf_text = std::fs::read(asset("gltf/animated.gltf")).unwrap();
    let glb = glb_from_json(&gltf_text);
    // The GLB form of the test asset loads like the .gltf.
    std::fs::write(folder.join("whole.glb"), &glb).unwrap();
    assert_eq!(
        Scene::load(folder.join("whole.glb"))
            .unwrap()
            .triangle_count(),
        3
    );
    let obj_text = std::fs::read(asset("obj/shapes.obj")).unwrap();
    let toml_text = std::fs::read(asset("scenes/example.toml")).unwrap();
    let noise: Vec<u8> = (0u32..4096)
        .map(|i| (i.wrapping_mul(2_654_435_761) >> 13) as u8)
        .collect();
    let mut cases: Vec<(&str, Vec<u8>)> = vec![
        ("obj", vec![]),
        ("gltf", vec![]),
        ("glb", vec![]),
        ("toml", vec![]),
    ];
    for extension in ["obj", "gltf", "glb", "toml"] {
        cases.push((extension, noise.clone()));
    }
    for fraction in [1, 3, 5, 7, 9] {
        let cut = |bytes: &[u8]| bytes[..bytes.len() * fraction / 10].to_vec();
        cases.push(("gltf", cut(&gltf_text)));
        cases.push(("glb", cut(&glb)));
        cases.push(("obj", cut(&obj_text)));
        cases.push(("toml", cut(&toml_text)));
    }
    for (index, (extension, bytes)) in cases.into_iter().enumerate() {
        let path = folder.join(format!("case{index}.{extension}"));
        std::fs::write(&path, &bytes).unwrap();
        // Ok or Err are both acceptable (a cut OBJ may still hold whole faces); a panic is not.
        if let Err(error) = Scene::load(&path) {
            assert!(!error.to_string().is_empty());
        }
    }
}

#[test]
fn shared_glb_truncated_anywhere_is_an_error_not_a_panic() {
    let Some(path) = shared("gltf/CesiumMan.glb") else {
        return;
    };
    let bytes = std::fs::read(path).unwrap();
    let folder = ScratchDir::new("scene-truncated");
    for fraction in [1, 10, 30, 50, 70, 90, 99] {
        let cut = folder.join(format!("cut{fraction}.glb"));
        std::fs::write(&cut, &bytes[..bytes.len() * fraction / 100]).unwrap();
        assert!(
            Scene::load(&cut).is_err(),
            "a GLB cut to {fraction}% must not load"
        );
    }
}

#[test]
fn a_material_library_named_twice_is_read_once() {
    let folder = ScratchDir::new("mtllib-twice");
    std::fs::copy(asset("obj/shapes.mtl"), folder.join("shapes.mtl")).unwrap();
    let triangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl glass\nf 1 2 3\n";
    std::fs::write(
        folder.join("once.obj"),
        format!("mtllib shapes.mtl\n{triangle}"),
    )
    .unwrap();
    let twice = format!("mtllib shapes.mtl\nmtllib shapes.mtl\n{triangle}");
    std::fs::write(folder.join("twice.obj"), twice).unwrap();
    let once = Scene::load(folder.join("once.obj")).unwrap();
    let twice = Scene::load(folder.join("twice.obj")).unwrap();
    assert_eq!(once.materials, twice.materials);
    let glass = twice.geometry.triangles[0].material as usize;
    assert_eq!(twice.materials[glass].name, "glass");
}

#[test]
fn mtl_tr_black_mirrors_and_plain_illum_map_as_documented() {
    let folder = ScratchDir::new("mtl-whitted");
    let mtl = "newmtl tinted\nKd 1 1 1\nTr 0.4\nNi 1.7\n\
               newmtl chrome\nKd 0 0 0\nKs 0 0 0\nillum 3\n\
               newmtl plastic\nKd 0.5 0.5 0.5\nKs 1 1 1\nillum 2\n";
    std::fs::write(folder.join("whitted.mtl"), mtl).unwrap();
    let mut obj = String::from("mtllib whitted.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n");
    for name in ["tinted", "chrome", "plastic"] {
        obj.push_str(&format!("usemtl {name}\nf 1 2 3\n"));
    }
    std::fs::write(folder.join("whitted.obj"), obj).unwrap();
    let scene = Scene::load(folder.join("whitted.obj")).unwrap();
    let material = |t: usize| &scene.materials[scene.geometry.triangles[t].material as usize];
    // Tr is 1 - d: 0.4 of the light goes through, refracted with Ni.
    assert_eq!(material(0).name, "tinted");
    assert!((material(0).transmission - 0.4).abs() < 1e-6);
    assert_eq!(material(0).ior, 1.7);
    // illum 3 with a black Ks is a perfect mirror; illum 2 is no mirror, whatever Ks.
    assert_eq!(material(1).mirror, [1.0; 3]);
    assert_eq!(material(1).transmission, 0.0);
    assert_eq!(
        (material(2).mirror, material(2).transmission),
        ([0.0; 3], 0.0)
    );
}
