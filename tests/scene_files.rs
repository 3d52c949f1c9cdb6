//! Scene files at the edges of the formats: malformed data the parsers underneath would panic
//! on is a typed error, and valid but unusual forms (one-value MTL colours, percent-encoded
//! URIs, mirrored nodes) load as the specs say.

mod common;

use std::path::PathBuf;

use common::ScratchDir;

use gridrt::scene::{Scene, SceneError};

/// Writes `contents` to `name` in the test's own scratch directory.
fn temp_file(dir: &ScratchDir, name: &str, contents: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

const TRIANGLE_OBJ: &str = "mtllib short.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl paint\nf 1 2 3\n";

#[test]
fn mtl_colours_with_one_value_mean_grey() {
    let scratch = ScratchDir::new("bad-input");
    temp_file(&scratch, "short.mtl", b"newmtl paint\nKd 0.25\nKs 0.5\n");
    let scene = Scene::load(temp_file(&scratch, "short.obj", TRIANGLE_OBJ.as_bytes())).unwrap();
    let paint = scene.materials.iter().find(|m| m.name == "paint").unwrap();
    assert_eq!(paint.base_color, [0.25; 3]);
    assert_eq!(paint.specular, [0.5; 3]);
}

#[test]
fn an_mtl_colour_with_two_values_is_an_error_not_a_crash() {
    let scratch = ScratchDir::new("bad-input");
    let dir = temp_file(&scratch, "two.mtl", b"newmtl paint\nKd 0.25 0.5\n");
    let obj = TRIANGLE_OBJ.replace("short.mtl", "two.mtl");
    let error = Scene::load(dir.with_file_name("two.obj").tap_write(obj.as_bytes())).unwrap_err();
    assert!(matches!(error, SceneError::InReference { .. }), "{error}");
    assert!(error.to_string().contains("two.obj:1: mtllib"), "{error}");
    assert!(error.to_string().contains("two.mtl:2"), "{error}");
}

/// Base64 of little-endian bytes, for a glTF data URI.
fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// One triangle whose index accessor has component type `index_type` (FLOAT is forbidden
/// for indices by the spec) and `index_count` elements.
fn gltf_with_index_type(index_type: u32, index_count: u32) -> String {
    let bytes = triangle_buffer(index_type);
    gltf_json(
        index_type,
        index_count,
        bytes.len(),
        &format!("data:application/octet-stream;base64,{}", base64(&bytes)),
    )
}

/// Three positions and three indices of `index_type`.
fn triangle_buffer(index_type: u32) -> Vec<u8> {
    let mut bytes = Vec::new();
    for v in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in 0..3u32 {
        if index_type == FLOAT {
            bytes.extend_from_slice(&(i as f32).to_le_bytes());
        } else {
            bytes.extend_from_slice(&i.to_le_bytes());
        }
    }
    bytes
}

/// A glTF of one triangle whose buffer of `len` bytes is at `uri`.
fn gltf_json(index_type: u32, index_count: u32, len: usize, uri: &str) -> String {
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
"buffers":[{{"byteLength":{len},"uri":"{uri}"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":12}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":{index_type},"count":{index_count},"type":"SCALAR"}}]}}"#,
    )
}

#[test]
fn the_same_gltf_with_u32_indices_loads() {
    let scratch = ScratchDir::new("bad-input");
    let path = temp_file(
        &scratch,
        "control.gltf",
        gltf_with_index_type(UNSIGNED_INT, 3).as_bytes(),
    );
    assert_eq!(Scene::load(path).unwrap().triangle_count(), 1);
}

#[test]
fn gltf_float_indices_are_an_error_not_a_crash() {
    let scratch = ScratchDir::new("bad-input");
    let path = temp_file(
        &scratch,
        "float_indices.gltf",
        gltf_with_index_type(FLOAT, 3).as_bytes(),
    );
    let error = Scene::load(&path).unwrap_err();
    assert!(matches!(error, SceneError::Invalid { .. }), "{error}");
    assert!(error.to_string().contains("float_indices.gltf"), "{error}");
    assert!(error.to_string().contains("indices"), "{error}");
}

#[test]
fn gltf_accessor_with_no_elements_is_an_error_not_a_crash() {
    let scratch = ScratchDir::new("bad-input");
    let path = temp_file(
        &scratch,
        "empty_accessor.gltf",
        gltf_with_index_type(UNSIGNED_INT, 0).as_bytes(),
    );
    let error = Scene::load(path).unwrap_err();
    assert!(matches!(error, SceneError::Invalid { .. }), "{error}");
}

trait TapWrite {
    fn tap_write(self, contents: &[u8]) -> PathBuf;
}

impl TapWrite for PathBuf {
    fn tap_write(self, contents: &[u8]) -> PathBuf {
        std::fs::write(&self, contents).unwrap();
        self
    }
}

#[test]
fn percent_encoded_buffer_uris_name_their_files() {
    let scratch = ScratchDir::new("bad-input");
    let bin = temp_file(&scratch, "tri mesh.bin", &triangle_buffer(UNSIGNED_INT));
    let json = gltf_json(UNSIGNED_INT, 3, 48, "tri%20mesh.bin");
    let scene = Scene::load(
        bin.with_file_name("encoded.gltf")
            .tap_write(json.as_bytes()),
    )
    .unwrap();
    assert_eq!(scene.triangle_count(), 1);
}

#[test]
fn mirrored_nodes_keep_their_front_faces() {
    let scratch = ScratchDir::new("bad-input");
    // The triangle is counter-clockwise seen from +z in mesh space; the node mirrors x.
    // glTF then makes the clockwise world-space order the front, which the loader stores as
    // counter-clockwise so that culling keeps the side facing +z.
    let json = gltf_with_index_type(UNSIGNED_INT, 3).replace(
        r#""nodes":[{"mesh":0}]"#,
        r#""nodes":[{"mesh":0,"scale":[-1,1,1]}]"#,
    );
    assert!(json.contains("scale"));
    let scene = Scene::load(temp_file(&scratch, "mirrored.gltf", json.as_bytes())).unwrap();
    let [a, b, c] = scene.world_triangles(0.0)[0];
    let normal = (b - a).cross(c - a);
    assert!(normal.z > 0.0, "front face turned away: {normal}");
}

/// A glTF of four vertices (a unit square in z = 0) and the indices 0, 1, 2, 3 drawn in
/// `mode`, with `extra` appended to the mesh's primitives.
fn square_gltf(mode: u32, extra: &str) -> String {
    let mut bytes = Vec::new();
    for v in [
        [0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
    ] {
        for c in v {
            bytes.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in 0..4u32 {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}},"indices":1,"mode":{mode}}}{extra}]}}],
"buffers":[{{"byteLength":{},"uri":"data:application/octet-stream;base64,{}"}}],
"bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":16}}],
"accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
{{"bufferView":1,"componentType":5125,"count":4,"type":"SCALAR"}}]}}"#,
        bytes.len(),
        base64(&bytes)
    )
}

#[test]
fn gltf_triangle_strips_and_fans_load_with_the_specs_winding() {
    let scratch = ScratchDir::new("bad-input");
    use glam::Vec3;
    let v = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
    // glTF 2.0, 3.7.2.1: strip triangle i is (i, i + 1 + i % 2, i + 2 - i % 2), fan
    // triangle i is (i + 1, i + 2, 0); both square's triangles face +z.
    for (mode, want) in [
        (5, [[v[0], v[1], v[2]], [v[1], v[3], v[2]]]),
        (6, [[v[1], v[2], v[0]], [v[2], v[3], v[0]]]),
    ] {
        let path = temp_file(
            &scratch,
            &format!("mode{mode}.gltf"),
            square_gltf(mode, "").as_bytes(),
        );
        let scene = Scene::load(&path).unwrap();
        assert_eq!(scene.world_triangles(0.0), want, "mode {mode}");
        assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    }
}

#[test]
fn gltf_points_and_lines_beside_triangles_are_skipped_with_a_warning() {
    let scratch = ScratchDir::new("bad-input");
    let lines = r#",{"attributes":{"POSITION":0},"indices":1,"mode":1}"#;
    let path = temp_file(
        &scratch,
        "with_lines.gltf",
        square_gltf(4, lines).as_bytes(),
    );
    let error = Scene::load(&path).unwrap_err();
    // Four indices are no triangle list: the triangles primitive itself is checked.
    assert!(error.to_string().contains("not a multiple of 3"), "{error}");
    let path = temp_file(
        &scratch,
        "fan_and_lines.gltf",
        square_gltf(6, lines).as_bytes(),
    );
    let scene = Scene::load(&path).unwrap();
    assert_eq!(scene.triangle_count(), 2);
    let warnings: Vec<String> = scene.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("mesh 0 primitive 1") && warnings[0].contains("Lines"),
        "{warnings:?}"
    );
    // With nothing but points the file has nothing to render, and says why.
    let path = temp_file(&scratch, "points.gltf", square_gltf(0, "").as_bytes());
    let error = Scene::load(&path).unwrap_err();
    assert!(
        matches!(error, SceneError::UnsupportedGltf { .. }),
        "{error}"
    );
    assert!(error.to_string().contains("Points"), "{error}");
}

#[test]
fn obj_faces_of_two_corners_and_undefined_materials_are_warnings_naming_the_line() {
    let scratch = ScratchDir::new("bad-input");
    temp_file(&scratch, "defined.mtl", b"newmtl paint\nKd 0.5 0.5 0.5\n");
    let obj = "mtllib defined.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl paint\nf 1 2 3\nf 1 2\n\
               usemtl nowhere\nf 3 2 1\nusemtl nowhere\nf 1 3 2\n";
    let scene = Scene::load(temp_file(&scratch, "dropped.obj", obj.as_bytes())).unwrap();
    assert_eq!(scene.triangle_count(), 3);
    let warnings: Vec<String> = scene.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(
        warnings[0].contains("line 7 with 2 corner(s)"),
        "{warnings:?}"
    );
    assert!(
        warnings[1].contains("usemtl 'nowhere' on line 8"),
        "{warnings:?}"
    );
}

#[test]
fn obj_sequences_with_a_missing_frame_name_it() {
    let scratch = ScratchDir::new("bad-input");
    let triangle = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let folder = |name: &str| {
        let dir = temp_file(&scratch, "folder_marker", b"").with_file_name(name);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    };
    let first = folder("gap");
    for frame in [0, 1, 3] {
        std::fs::write(first.join(format!("f_{frame:03}.obj")), triangle).unwrap();
    }
    let error = Scene::load(first.join("f_%03d.obj")).unwrap_err();
    let message = error.to_string();
    assert!(matches!(error, SceneError::Invalid { .. }), "{message}");
    assert!(
        message.contains("frame 2")
            && message.contains("f_002.obj")
            && message.contains("f_003.obj"),
        "{message}"
    );
    // Numbers from 5 on: neither 0 nor 1 exists.
    let late = folder("late");
    std::fs::write(late.join("f_5.obj"), triangle).unwrap();
    let error = Scene::load(late.join("f_%d.obj")).unwrap_err();
    assert!(
        error.to_string().contains("first frame found is 5"),
        "{error}"
    );
    // Without a gap the sequence loads (no later frame is mistaken for one).
    std::fs::remove_file(first.join("f_003.obj")).unwrap();
    std::fs::write(first.join("f_0003.obj"), triangle).unwrap();
    assert!(Scene::load(first.join("f_%03d.obj")).is_ok());
}

#[test]
fn toml_materials_and_lights_that_cannot_be_shaded_are_errors_naming_the_line() {
    let scratch = ScratchDir::new("bad-input");
    let shape = "[[objects]]\nbox = { size = [1, 1, 1] }\nmaterial = \"m\"\n";
    for (body, line, expected) in [
        ("[[materials]]\nname = \"m\"\nbase_color = [0.5, nan, 0.5]\n", 4, "finite"),
        ("[[materials]]\nname = \"m\"\nmirror = -0.5\n", 4, ">= 0"),
        ("[[materials]]\nname = \"m\"\ntransmission = 1.5\n", 4, "0..1"),
        ("[[materials]]\nname = \"m\"\ntransmission = 1\nior = 0\n", 4, "ior"),
        ("[[materials]]\nname = \"m\"\n[[materials]]\nname = \"m\"\n", 6, "defined above"),
        (
            "[[materials]]\nname = \"m\"\n[[lights]]\nkind = \"point\"\nposition = [nan, 1, 0]\nintensity = 1\n",
            6,
            "position: values must be finite",
        ),
        (
            "[[materials]]\nname = \"m\"\n[[lights]]\nkind = \"point\"\nposition = [0, 3, 0]\nintensity = 1\ncolor = [1, -1, 1]\n",
            6,
            "color must be >= 0",
        ),
        (
            "[[materials]]\nname = \"m\"\n[camera]\neye = [{ time = 0, value = [0, 0, 5] }, { time = 1, value = [0, inf, 5] }]\ntarget = [0, 0, 0]\n",
            6,
            "camera eye: values must be finite",
        ),
    ] {
        let text = format!("{shape}{body}");
        let error = Scene::load(temp_file(&scratch, "shade.toml", text.as_bytes())).unwrap_err();
        let message = error.to_string();
        assert!(matches!(error, SceneError::Invalid { .. }), "{message}");
        assert!(message.contains(&format!("shade.toml:{line}:")), "{message}");
        assert!(message.contains(expected), "{text}\n{message}");
    }
}

#[test]
fn caller_materials_that_cannot_be_shaded_are_typed_errors() {
    use gridrt::scene::{Material, MeshInput, SceneInput, SceneInputError};
    let mesh = MeshInput::new(
        "triangle",
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![[0, 1, 2]],
    );
    let mut glass = Material::diffuse("glass", [1.0; 3]);
    glass.transmission = 1.0;
    glass.ior = f32::NAN;
    let error = SceneInput::new()
        .mesh(mesh)
        .material(Material::fallback())
        .material(glass)
        .build()
        .unwrap_err();
    assert!(
        matches!(error, SceneInputError::Material { material: 1, .. }),
        "{error}"
    );
}

#[test]
fn geometry_too_large_to_frame_names_the_generated_camera() {
    let scratch = ScratchDir::new("bad-input");
    // Bounds of 1e19: the camera framing them would stand beyond the 1e15 that f32 keeps
    // in the camera's basis (it used to be refused as "eye and target coincide").
    let obj = "v 0 0 0\nv 1e19 0 0\nv 0 1e19 0\nf 1 2 3\n";
    let error = Scene::load(temp_file(&scratch, "vast.obj", obj.as_bytes())).unwrap_err();
    let message = error.to_string();
    assert!(matches!(error, SceneError::Invalid { .. }), "{message}");
    assert!(
        message.contains("none given; generated at eye [5e18, 5e18,")
            && message.contains("at most 1e15 in magnitude"),
        "{message}"
    );
    // Within the bound it loads.
    let obj = obj.replace("1e19", "1e14");
    assert!(Scene::load(temp_file(&scratch, "large.obj", obj.as_bytes())).is_ok());
}

#[test]
fn gltf_alpha_modes_are_warnings_not_silently_opaque() {
    let scratch = ScratchDir::new("bad-input");
    let json = square_gltf(6, "")
        .replace(r#""mode":6}"#, r#""mode":6,"material":0}"#)
        .replace(
            r#""meshes""#,
            r#""materials":[{"alphaMode":"MASK","alphaCutoff":0.5}],"meshes""#,
        );
    let scene = Scene::load(temp_file(&scratch, "masked.gltf", json.as_bytes())).unwrap();
    let warnings: Vec<String> = scene.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("alphaMode Mask of material 0"),
        "{warnings:?}"
    );
}

#[test]
fn toml_values_of_the_wrong_shape_name_the_forms_they_may_take() {
    let scratch = ScratchDir::new("bad-input");
    for (field, value, expected) in [
        ("translate", "\"up\"", "[x, y, z]"),
        ("translate", "[1, 2]", "list of keys"),
        ("scale", "{ x = 1 }", "[x, y, z]"),
    ] {
        let text = format!("[[objects]]\nbox = {{ size = [1, 1, 1] }}\n{field} = {value}\n");
        let error = Scene::load(temp_file(&scratch, "shape.toml", text.as_bytes())).unwrap_err();
        let message = error.to_string();
        assert!(message.contains("shape.toml:3:"), "{message}");
        assert!(message.contains(expected), "{text}\n{message}");
        assert!(!message.contains("untagged"), "{message}");
    }
    let text = "[[objects]]\nbox = { size = [1, 1, 1] }\nmaterial = \"m\"\n\
                [[materials]]\nname = \"m\"\nmirror = \"shiny\"\n";
    let message = Scene::load(temp_file(&scratch, "mirror.toml", text.as_bytes()))
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("mirror.toml:6:") && message.contains("one number or [r, g, b]"),
        "{message}"
    );
}

#[test]
fn obj_statements_separated_by_tabs_load() {
    let scratch = ScratchDir::new("bad-input");
    temp_file(
        &scratch,
        "tabbed.mtl",
        b"newmtl\tpaint\nKd\t0.25 0.5 0.75\n",
    );
    let obj = "mtllib\ttabbed.mtl\nv\t0 0 0\nv 1\t0 0\nv 0 1 0\nusemtl\tpaint\nf\t1 2 3\n";
    let scene = Scene::load(temp_file(&scratch, "tabbed.obj", obj.as_bytes())).unwrap();
    assert!(scene.warnings.is_empty(), "{:?}", scene.warnings);
    let paint = scene.materials.iter().find(|m| m.name == "paint").unwrap();
    assert_eq!(paint.base_color, [0.25, 0.5, 0.75]);
}

#[test]
fn obj_mtllib_lines_may_name_several_libraries() {
    let scratch = ScratchDir::new("bad-input");
    temp_file(&scratch, "first.mtl", b"newmtl red\nKd 1 0 0\n");
    temp_file(&scratch, "second.mtl", b"newmtl blue\nKd 0 0 1\n");
    let obj = "mtllib first.mtl second.mtl absent.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n\
               usemtl blue\nf 1 2 3\nusemtl red\nf 1 3 2\n";
    let scene = Scene::load(temp_file(&scratch, "libraries.obj", obj.as_bytes())).unwrap();
    let colour = |name: &str| {
        scene
            .materials
            .iter()
            .find(|m| m.name == name)
            .map(|m| m.base_color)
    };
    assert_eq!(colour("red"), Some([1.0, 0.0, 0.0]));
    assert_eq!(colour("blue"), Some([0.0, 0.0, 1.0]));
    let warnings: Vec<String> = scene.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("line 1: mtllib \"absent.mtl\""),
        "{warnings:?}"
    );
    // Triangle 0 is blue, triangle 1 red.
    let materials = &scene.geometry_at(0.0).triangles;
    assert_eq!(scene.materials[materials[0].material as usize].name, "blue");
    assert_eq!(scene.materials[materials[1].material as usize].name, "red");
}

#[test]
fn mtl_ni_zero_on_glass_is_warned_of_and_replaced() {
    let scratch = ScratchDir::new("bad-input");
    temp_file(
        &scratch,
        "glass.mtl",
        b"newmtl glass\nKd 1 1 1\nd 0.5\nNi 0\nnewmtl opaque\nNi 0\n",
    );
    let obj = "mtllib glass.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl glass\nf 1 2 3\n\
               usemtl opaque\nf 1 3 2\n";
    let scene = Scene::load(temp_file(&scratch, "glass.obj", obj.as_bytes())).unwrap();
    let glass = scene.materials.iter().find(|m| m.name == "glass").unwrap();
    assert_eq!((glass.transmission, glass.ior), (0.5, 1.5));
    assert_eq!(glass.problem(), None);
    let warnings: Vec<String> = scene.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert!(
        warnings[0].contains("Ni 0 of transparent material 'glass'"),
        "{warnings:?}"
    );
}
