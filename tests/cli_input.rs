//! Bad input on the command line: numeric flags out of range are rejected with a message
//! before any GPU work, and errors in files that a scene refers to name the file the user
//! passed, the reference as written, the file it resolves to and why.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::ScratchDir;

fn gridrt(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_gridrt"))
        .args(args)
        .output()
        .expect("gridrt runs")
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A fresh folder for one test's files.
fn folder(name: &str) -> ScratchDir {
    ScratchDir::new(&format!("cli-input-{name}"))
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `gridrt render` with `flags` fails, and its message names the flag and says why.
fn rejected(flags: &[&str], expected: &str) {
    let mut args = vec!["render", "--quiet", "--out", "never_written_####.png"];
    args.extend_from_slice(flags);
    let output = gridrt(&args);
    let message = stderr(&output);
    assert!(!output.status.success(), "{flags:?} was accepted");
    assert!(message.contains(expected), "{flags:?}: {message}");
}

#[test]
fn exposure_and_light_scale_reject_nan_infinity_and_negative_values() {
    for flag in ["--exposure", "--light-scale"] {
        for value in [
            "nan", "NaN", "inf", "-inf", "-1", "-0.001", "1e39", "bright",
        ] {
            let expected = if value == "bright" {
                "expected a number"
            } else {
                "must be a finite number >= 0"
            };
            rejected(&[flag, value], expected);
            rejected(&[&format!("{flag}={value}")], flag);
        }
    }
}

#[test]
fn camera_flags_reject_nan_zero_and_absurd_values() {
    for fov in ["nan", "0", "-30", "180", "1e9", "inf"] {
        rejected(&["--fov", fov], "must be a number of degrees in (0, 180)");
    }
    for flag in ["--eye", "--target", "--up"] {
        rejected(&[flag, "nan,0,0"], "expected three finite numbers");
        rejected(&[flag, "1,2"], "expected three finite numbers");
        rejected(&[flag, "1,2,3,4"], "expected three finite numbers");
        rejected(&[flag, "-1e30,0,0"], "at most 1e15 in magnitude");
    }
    rejected(&["--up", "0,0,0"], "must be a non-zero direction");
}

#[test]
fn grid_flags_reject_zero_and_values_past_the_workgroup_limits() {
    rejected(&["--tile-size", "0"], "0 is not in 1..=16");
    rejected(&["--tile-size", "17"], "17 is not in 1..=16");
    rejected(
        &["--tile-size", "-1"],
        "invalid value '-1' for '--tile-size",
    );
    rejected(&["--slices", "0"], "0 is not in 1..=1024");
    rejected(&["--slices", "4294967296"], "--slices");
    for near in ["0", "-0.001", "nan", "inf", "-inf", "1e39"] {
        rejected(&["--near-clip", near], "must be a finite depth > 0");
    }
    rejected(&["--tiles-per-group", "0"], "0 is not in 1..=4");
    rejected(&["--tiles-per-group", "5"], "5 is not in 1..=4");
    rejected(
        &["--tile-size", "16", "--tiles-per-group", "2"],
        "--tile-size 16 x --tiles-per-group 2 must be at most 16",
    );
}

#[test]
fn out_names_a_png_or_exr_file_or_says_what_is_missing() {
    let dir = folder("out");
    for (out, expected) in [
        ("frame_####.jpg", "must end in .png or .exr"),
        ("frames/", "must end in .png or .exr"),
        (
            "frames/.png",
            "has no file name before \".png\" (for example frame_####.png)",
        ),
        ("frames/.EXR", "has no file name before \".EXR\""),
    ] {
        let out = dir.join(out).display().to_string();
        let output = gridrt(&["render", "--quiet", "--out", &out]);
        let message = stderr(&output);
        assert!(!output.status.success(), "--out {out} was accepted");
        assert!(message.contains(expected), "--out {out}: {message}");
    }
    assert!(
        !dir.join("frames").exists(),
        "a rejected --out created its folder"
    );
}

#[test]
fn size_and_frames_reject_zero_overflow_and_unbounded_runs() {
    for size in [
        "0x64",
        "64x0",
        "16385x16",
        "64",
        "axb",
        "4294967296x1",
        "-1x5",
    ] {
        rejected(&["--size", size], "--size");
    }
    rejected(&["--frames", "5..5"], "selects no frame");
    rejected(
        &["--frames", "0..=18446744073709551615"],
        "--frames expects",
    );
    rejected(&["--frames", "0..99999999999"], "at most 1000000 per run");
    rejected(&["--frames", "-1..3"], "--frames expects");
    rejected(
        &["--size", "-1x5"],
        "must be a whole number from 1 to 16384",
    );
}

#[test]
fn a_missing_gltf_buffer_names_the_gltf_the_uri_and_the_resolved_file() {
    let dir = folder("gltf-buffer");
    let scene = write(
        &dir,
        "scene.gltf",
        r#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 36, "uri": "nope.bin"}]}"#,
    );
    let output = gridrt(&["info", scene.to_str().unwrap()]);
    let message = stderr(&output);
    assert!(!output.status.success());
    let expected = format!(
        "{}: buffer 0 references \"nope.bin\" ({}): cannot read file: ",
        scene.display(),
        dir.join("nope.bin").display()
    );
    assert!(
        message.contains(&expected),
        "{message}\nexpected {expected}"
    );
}

#[test]
fn a_missing_gltf_image_is_a_warning_naming_the_gltf_the_uri_and_the_resolved_file() {
    let dir = folder("gltf-image");
    let scene = write(
        &dir,
        "scene.gltf",
        r#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 36, "uri": "data:application/octet-stream;base64,AAAAAAAAAAAAAAAAAACAPwAAAAAAAAAAAAAAAAAAgD8AAAAA"}], "bufferViews": [{"buffer": 0, "byteLength": 36}], "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}], "images": [{"uri": "nope%20tex.png"}], "textures": [{"source": 0}], "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}], "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "material": 0}]}], "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}"#,
    );
    let output = gridrt(&["info", scene.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{}", stderr(&output));
    let expected = format!(
        "warning: {}: texture image 0 \"nope%20tex.png\" ({}) not loaded: cannot read file: ",
        scene.display(),
        dir.join("nope tex.png").display()
    );
    assert!(stdout.contains(&expected), "{stdout}\nexpected {expected}");
}

#[test]
fn obj_references_name_the_obj_the_library_and_the_line() {
    let dir = folder("obj");
    let triangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl paint\nf 1 2 3\n";
    // A library that cannot be read is a warning naming the mtllib line and the file.
    let missing = write(&dir, "missing.obj", &format!("mtllib nope.mtl\n{triangle}"));
    let output = gridrt(&["info", missing.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{}", stderr(&output));
    let expected = format!(
        "warning: {}: material library not loaded: line 1: mtllib \"nope.mtl\" ({}): cannot read file",
        missing.display(),
        dir.join("nope.mtl").display()
    );
    assert!(stdout.contains(&expected), "{stdout}\nexpected {expected}");
    // A malformed library is an error naming the OBJ's line and the library's.
    write(&dir, "bad.mtl", "newmtl paint\nKd 0.5 oops 0.5\n");
    let bad = write(
        &dir,
        "bad.obj",
        &format!("# comment\nmtllib bad.mtl\n{triangle}"),
    );
    let output = gridrt(&["info", bad.to_str().unwrap()]);
    let message = stderr(&output);
    assert!(!output.status.success());
    let expected = format!(
        "{}:2: mtllib \"bad.mtl\": {}:2: parse error: Kd component 'oops' is not a number",
        bad.display(),
        dir.join("bad.mtl").display()
    );
    assert!(
        message.contains(&expected),
        "{message}\nexpected {expected}"
    );
    // A texture that cannot be read is a warning naming the OBJ, the material and the library.
    write(&dir, "textured.mtl", "newmtl paint\nmap_Kd nope.png\n");
    let textured = write(
        &dir,
        "textured.obj",
        &format!("mtllib textured.mtl\n{triangle}"),
    );
    let output = gridrt(&["info", textured.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{}", stderr(&output));
    let expected = format!(
        "warning: {}: texture map_Kd \"nope.png\" ({}) of material 'paint' in {} not loaded: cannot read file",
        textured.display(),
        dir.join("nope.png").display(),
        dir.join("textured.mtl").display()
    );
    assert!(stdout.contains(&expected), "{stdout}\nexpected {expected}");
}

#[test]
fn toml_references_name_the_toml_line_the_mesh_and_its_error() {
    let dir = folder("toml");
    let missing = write(
        &dir,
        "missing.toml",
        "# a scene\n[[objects]]\nname = \"a\"\nmesh = \"meshes/nope.obj\"\n",
    );
    let output = gridrt(&["info", missing.to_str().unwrap()]);
    let message = stderr(&output);
    assert!(!output.status.success());
    let expected = format!(
        "{}:2:1: object 'a' mesh references \"meshes/nope.obj\" ({}): cannot read file: ",
        missing.display(),
        dir.join("meshes/nope.obj").display()
    );
    assert!(
        message.contains(&expected),
        "{message}\nexpected {expected}"
    );

    write(&dir, "bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 7\n");
    let bad = write(
        &dir,
        "bad.toml",
        "[[objects]]\nname = \"b\"\nmesh = \"bad.obj\"\n",
    );
    let output = gridrt(&["info", bad.to_str().unwrap()]);
    let message = stderr(&output);
    assert!(!output.status.success());
    let expected = format!(
        "{}:1:1: object 'b' mesh \"bad.obj\": {}:3: parse error: ",
        bad.display(),
        dir.join("bad.obj").display()
    );
    assert!(
        message.contains(&expected),
        "{message}\nexpected {expected}"
    );

    // A glTF included by the TOML, whose buffer is missing: the whole chain is named.
    write(
        &dir,
        "rig.gltf",
        r#"{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 36, "uri": "rig.bin"}]}"#,
    );
    let chained = write(&dir, "chain.toml", "[[objects]]\nmesh = \"rig.gltf\"\n");
    let output = gridrt(&["info", chained.to_str().unwrap()]);
    let message = stderr(&output);
    let expected = format!(
        "{}:1:1: object 'object 0' mesh \"rig.gltf\": {}: buffer 0 references \"rig.bin\" ({}): cannot read file",
        chained.display(),
        dir.join("rig.gltf").display(),
        dir.join("rig.bin").display()
    );
    assert!(
        message.contains(&expected),
        "{message}\nexpected {expected}"
    );

    let textured = write(
        &dir,
        "textured.toml",
        "[[materials]]\nname = \"m\"\ntexture = \"nope.png\"\n[[objects]]\nbox = { size = [1, 1, 1] }\nmaterial = \"m\"\n",
    );
    let output = gridrt(&["info", textured.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "{}", stderr(&output));
    let expected = format!(
        "warning: {}: texture \"nope.png\" ({}) of material 'm' not loaded: cannot read file",
        textured.display(),
        dir.join("nope.png").display()
    );
    assert!(stdout.contains(&expected), "{stdout}\nexpected {expected}");
}

#[test]
fn toml_lights_that_cannot_shine_are_errors_naming_the_line() {
    // As `SceneInput` refuses them: found probing `gridrt render` with odd TOML lights,
    // which loaded and rendered a dark (negative, zero-range) or NaN-directed (zero spot
    // direction) light.
    let dir = folder("lights");
    for (name, light, reason) in [
        ("negative", "kind = \"point\"\nposition = [0, 2, 0]\nintensity = -1", "intensity must be finite and >= 0"),
        (
            "keyed",
            "kind = \"point\"\nposition = [0, 2, 0]\nintensity = [{ time = 0, value = 1 }, { time = 1, value = -2 }]",
            "intensity must be finite and >= 0",
        ),
        ("nan", "kind = \"point\"\nposition = [0, 2, 0]\nintensity = nan", "intensity must be finite and >= 0"),
        ("zero range", "kind = \"point\"\nposition = [0, 2, 0]\nintensity = 1\nrange = 0", "range must be finite and > 0"),
        ("negative range", "kind = \"point\"\nposition = [0, 2, 0]\nintensity = 1\nrange = -3", "range must be finite and > 0"),
        (
            "spot",
            "kind = \"spot\"\nposition = [0, 2, 0]\nintensity = 1\ndirection = [0, 0, 0]",
            "a spot light needs a non-zero direction",
        ),
    ] {
        let path = write(
            &dir,
            &format!("{name}.toml"),
            &format!("[[objects]]\nbox = {{ size = [1, 1, 1] }}\n\n[[lights]]\n{light}\n"),
        );
        let output = gridrt(&["info", path.to_str().unwrap()]);
        let message = stderr(&output);
        assert!(!output.status.success(), "{name} was accepted");
        let expected = format!("{}:4:1: invalid light 'light': {reason}", path.display());
        assert!(message.contains(&expected), "{name}: {message}\nexpected {expected}");
    }
    // Zero intensity is a light switched off, and a point light needs no direction.
    let off = write(
        &dir,
        "off.toml",
        "[[objects]]\nbox = { size = [1, 1, 1] }\n[[lights]]\nkind = \"point\"\nposition = [0, 2, 0]\nintensity = 0\ndirection = [0, 0, 0]\n",
    );
    let output = gridrt(&["info", off.to_str().unwrap()]);
    assert!(output.status.success(), "{}", stderr(&output));
}

/// A ray stream that never ends is cut off with a message instead of filling memory; a
/// pipe of a few rays is read as a file is.
#[cfg(target_os = "linux")]
#[test]
fn trace_reads_rays_from_streams_with_a_bound() {
    let dir = folder("ray-streams");
    let hits = dir.join("hits.bin");
    let output = gridrt(&[
        "trace",
        "--rays",
        "/dev/zero",
        "--out",
        hits.to_str().unwrap(),
    ]);
    let message = stderr(&output);
    assert!(!output.status.success());
    assert!(
        message.contains("/dev/zero: not a regular file, and it holds more than"),
        "{message}"
    );
    assert!(!hits.exists());
    // One ray through a pipe: traced, one 16-byte hit written.
    let mut ray = Vec::new();
    for word in [0f32, 0.0, 5.0, 0.0, 0.0, 0.0, -1.0, 1e30] {
        ray.extend_from_slice(&word.to_le_bytes());
    }
    let mut child = Command::new(env!("CARGO_BIN_EXE_gridrt"))
        .args([
            "trace",
            "--rays",
            "/dev/stdin",
            "--out",
            hits.to_str().unwrap(),
        ])
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("gridrt runs");
    std::io::Write::write_all(&mut child.stdin.take().unwrap(), &ray).unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    assert_eq!(std::fs::metadata(&hits).unwrap().len(), 16);
}
