//! Fuzzing of the scene loaders (OBJ + MTL, glTF / GLB, TOML) on stable Rust.
//!
//! A structure-aware mutator works over a seed corpus built from `assets/`: lines, numbers and
//! keywords of the text formats, nodes of glTF's JSON, GLB chunks and binary buffers. Every
//! case is a set of files (the scene file and the files it refers to: MTL libraries,
//! textures, buffers, included meshes, OBJ frames) written to a scratch folder and loaded with
//! `Scene::load`, as a user's files would be. Mutants that make the loader answer in a new way
//! (a new error kind, a new warning count, ...) join the corpus.
//!
//! Each case must:
//! - not panic (the loader's own `catch_unwind` guard does not hide it: a panic hook counts),
//! - finish within [`TIME_LIMIT`] (a watchdog thread aborts the process otherwise, leaving the
//!   case in the scratch folder it prints),
//! - allocate at peak no more than [`ALLOCATION_MULTIPLE`] × the bytes of all its files +
//!   [`ALLOCATION_SLACK`], measured by the counting global allocator of this test binary;
//!   TOML files also get [`BYTES_PER_PROCEDURAL_TRIANGLE`] for each of the at most
//!   [`MAX_PROCEDURAL_TRIANGLES`] triangles their procedural shapes may make (the one input
//!   whose size is not proportional to its bytes).
//!
//! The suite runs a short, deterministic run per loader (`SHORT_EXECS`) and replays every case
//! kept in `tests/fuzz_regressions/<loader>/<case>/` (its scene file is `scene.<ext>`).
//! A long run (the numbers in the README came from it):
//!
//! ```text
//! GRIDRT_FUZZ_EXECS=1000000 nice -n 10 cargo test --release --test fuzz_loaders -- \
//!     --ignored --nocapture --test-threads 1
//! ```
//!
//! `GRIDRT_FUZZ_SEED` picks another seed; a failing case is written to
//! `target/fuzz-failures/<loader>-<seed>-<exec>/`, ready to be moved into
//! `tests/fuzz_regressions/`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use gridrt::scene::Scene;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Peak heap allocated by one load may reach this multiple of the case's total file size
/// (seen: 130x for OBJ files of many tiny objects, each a mesh with its own arrays)...
const ALLOCATION_MULTIPLE: usize = 256;
/// ... plus this much for fixed costs ...
const ALLOCATION_SLACK: usize = 16 << 20;
/// ... plus, for TOML files, this much per procedural triangle they may make
/// (`MAX_PROCEDURAL_TRIANGLES` = 2^21 in all).
const BYTES_PER_PROCEDURAL_TRIANGLE: usize = 160;
const MAX_PROCEDURAL_TRIANGLES: usize = 1 << 21;
/// One load may take at most this long (release build; the watchdog aborts past it).
const TIME_LIMIT: Duration = Duration::from_secs(30);
/// Executions per loader in the test suite's short run.
const SHORT_EXECS: u64 = 1500;

// ---------------------------------------------------------------------------------------------
// Counting allocator: per-thread live bytes and their peak, so parallel tests do not mix.

struct CountingAllocator;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
    /// The last panic's message and location on this thread, if one happened since reset.
    static LOADING: Cell<bool> = const { Cell::new(false) };
    static PANIC: std::cell::RefCell<Option<String>> = const { std::cell::RefCell::new(None) };
}

fn count(delta: isize) {
    // `try_with`: thread-local storage may be gone while a thread exits.
    let _ = LIVE.try_with(|live| {
        let now = live.get() + delta;
        live.set(now);
        let _ = PEAK.try_with(|peak| peak.set(peak.get().max(now)));
    });
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let pointer = System.alloc(layout);
        if !pointer.is_null() {
            count(layout.size() as isize);
        }
        pointer
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let pointer = System.alloc_zeroed(layout);
        if !pointer.is_null() {
            count(layout.size() as isize);
        }
        pointer
    }
    unsafe fn dealloc(&self, pointer: *mut u8, layout: Layout) {
        System.dealloc(pointer, layout);
        count(-(layout.size() as isize));
    }
    unsafe fn realloc(&self, pointer: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let moved = System.realloc(pointer, layout, new_size);
        if !moved.is_null() {
            count(new_size as isize - layout.size() as isize);
        }
        moved
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

/// Runs `work`, returning its result and the peak extra heap it allocated on this thread.
fn measure_peak<T>(work: impl FnOnce() -> T) -> (T, usize) {
    let start = LIVE.with(Cell::get);
    PEAK.with(|peak| peak.set(start));
    let result = work();
    let peak = PEAK.with(Cell::get);
    (result, (peak - start).max(0) as usize)
}

fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            // Panics inside a load are findings, reported once with the case; others (a
            // failing assertion of this file) print as usual.
            if LOADING.with(Cell::get) {
                PANIC.with(|p| *p.borrow_mut() = Some(info.to_string()));
            } else {
                default(info);
            }
        }));
    });
}

// ---------------------------------------------------------------------------------------------
// Cases: a scene file and the files it refers to.

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Loader {
    Obj,
    Gltf,
    Toml,
}

impl Loader {
    fn name(self) -> &'static str {
        match self {
            Loader::Obj => "obj",
            Loader::Gltf => "gltf",
            Loader::Toml => "toml",
        }
    }
}

/// Files by relative path; the first is the scene file passed to `Scene::load`.
#[derive(Debug, Clone)]
struct Case {
    files: Vec<(String, Vec<u8>)>,
}

impl Case {
    fn bytes(&self) -> usize {
        self.files.iter().map(|(_, b)| b.len()).sum()
    }

    /// Writes the files into a fresh `folder`, which stays.
    fn write(&self, folder: &Path) {
        let _ = std::fs::remove_dir_all(folder);
        for (name, bytes) in &self.files {
            let path = folder.join(name);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::write(path, bytes).unwrap();
        }
    }

    fn read(folder: &Path) -> Case {
        let mut files = Vec::new();
        let mut pending = vec![folder.to_path_buf()];
        while let Some(dir) = pending.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    pending.push(path);
                } else {
                    let name = path
                        .strip_prefix(folder)
                        .unwrap()
                        .to_string_lossy()
                        .into_owned();
                    files.push((name, std::fs::read(&path).unwrap()));
                }
            }
        }
        let main = files
            .iter()
            .position(|(name, _)| {
                Path::new(name)
                    .file_stem()
                    .is_some_and(|stem| stem == "scene")
                    && Path::new(name)
                        .parent()
                        .is_some_and(|p| p.file_name().is_none() || p.ends_with("scenes"))
            })
            .unwrap_or_else(|| panic!("{}: no scene.<ext> file", folder.display()));
        files.swap(0, main);
        Case { files }
    }
}

/// A folder holding the case under test; only files that differ from the last case are
/// rewritten (most mutants change one file).
struct Scratch {
    folder: PathBuf,
    written: std::collections::HashMap<String, Vec<u8>>,
}

impl Scratch {
    fn new(folder: PathBuf) -> Scratch {
        let _ = std::fs::remove_dir_all(&folder);
        Scratch {
            folder,
            written: Default::default(),
        }
    }

    fn write(&mut self, case: &Case) {
        let stale: Vec<String> = self
            .written
            .keys()
            .filter(|name| !case.files.iter().any(|(n, _)| n == *name))
            .cloned()
            .collect();
        for name in stale {
            let _ = std::fs::remove_file(self.folder.join(&name));
            self.written.remove(&name);
        }
        for (name, bytes) in &case.files {
            if self.written.get(name) != Some(bytes) {
                let path = self.folder.join(name);
                std::fs::create_dir_all(path.parent().unwrap()).unwrap();
                std::fs::write(path, bytes).unwrap();
                self.written.insert(name.clone(), bytes.clone());
            }
        }
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.folder);
    }
}

fn asset(relative: &str) -> Vec<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(relative);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn base64_decode(text: &str) -> Vec<u8> {
    let value = |c: u8| match c {
        b'A'..=b'Z' => c - b'A',
        b'a'..=b'z' => c - b'a' + 26,
        b'0'..=b'9' => c - b'0' + 52,
        b'+' => 62,
        _ => 63,
    };
    let digits: Vec<u8> = text.bytes().filter(|&c| c != b'=').map(value).collect();
    digits
        .chunks(4)
        .flat_map(|chunk| {
            let bits =
                chunk.iter().fold(0u32, |acc, &d| (acc << 6) | d as u32) << (6 * (4 - chunk.len()));
            let bytes = bits.to_be_bytes();
            bytes[1..chunk.len()].to_vec()
        })
        .collect()
}

/// A GLB container of `json` and an optional binary chunk.
fn glb(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let pad = |bytes: &[u8], with: u8| {
        let mut padded = bytes.to_vec();
        while padded.len() % 4 != 0 {
            padded.push(with);
        }
        padded
    };
    let json = pad(json, b' ');
    let bin = bin.map(|b| pad(b, 0));
    let total = 12 + 8 + json.len() + bin.as_ref().map_or(0, |b| 8 + b.len());
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    if let Some(bin) = bin {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
    }
    out
}

/// glTF seeds: the assets as given, with their data-URI buffer moved to an external file, and
/// as GLB with a binary chunk.
fn gltf_seeds() -> Vec<Case> {
    let mut seeds = Vec::new();
    for name in [
        "gltf/animated.gltf",
        "gltf/sparse.gltf",
        "bad/lines.gltf",
        "bad/broken.gltf",
        "bad/draco_required.gltf",
        "bad/missing_buffer.gltf",
    ] {
        let text = asset(name);
        seeds.push(Case {
            files: vec![("scene.gltf".into(), text.clone())],
        });
        let Ok(mut json) = serde_json::from_slice::<serde_json::Value>(&text) else {
            continue;
        };
        let Some(uri) = json
            .pointer("/buffers/0/uri")
            .and_then(|u| u.as_str())
            .map(str::to_string)
        else {
            continue;
        };
        let Some((_, data)) = uri.split_once(";base64,") else {
            continue;
        };
        let bin = base64_decode(data);
        json["buffers"][0]["uri"] = "scene.bin".into();
        seeds.push(Case {
            files: vec![
                ("scene.gltf".into(), serde_json::to_vec(&json).unwrap()),
                ("scene.bin".into(), bin.clone()),
            ],
        });
        json["buffers"][0].as_object_mut().unwrap().remove("uri");
        seeds.push(Case {
            files: vec![(
                "scene.glb".into(),
                glb(&serde_json::to_vec(&json).unwrap(), Some(&bin)),
            )],
        });
    }
    seeds
}

fn obj_seeds() -> Vec<Case> {
    let shapes = vec![
        ("scene.obj".to_string(), asset("obj/shapes.obj")),
        ("shapes.mtl".to_string(), asset("obj/shapes.mtl")),
        ("checker.png".to_string(), asset("obj/checker.png")),
    ];
    let mut seeds = vec![Case { files: shapes }];
    for name in [
        "bad/bad_face.obj",
        "bad/empty.obj",
        "bad/missing_library.obj",
        "bad/non_finite.obj",
        "bad/zero_area.obj",
        "obj/frames/frame_001.obj",
    ] {
        seeds.push(Case {
            files: vec![("scene.obj".into(), asset(name))],
        });
    }
    seeds.push(Case {
        files: vec![
            ("scene.obj".into(), asset("bad/bad_material.obj")),
            ("bad_material.mtl".into(), asset("bad/bad_material.mtl")),
        ],
    });
    seeds
}

fn toml_seeds() -> Vec<Case> {
    // The example scene with the files it includes, laid out as in assets/.
    let mut example = vec![(
        "scenes/scene.toml".to_string(),
        asset("scenes/example.toml"),
    )];
    for name in [
        "obj/shapes.obj",
        "obj/shapes.mtl",
        "obj/checker.png",
        "obj/frames/frame_000.obj",
        "obj/frames/frame_001.obj",
        "obj/frames/frame_002.obj",
    ] {
        example.push((name.to_string(), asset(name)));
    }
    // The small glTF asset stands in for the animated one: the glTF loader has its own run.
    example.push(("gltf/animated.gltf".to_string(), asset("gltf/sparse.gltf")));
    let mut seeds = vec![Case { files: example }];
    for name in [
        "bad/decreasing_keys.toml",
        "bad/lights_only.toml",
        "bad/two_sources.toml",
        "bad/unknown_key.toml",
        "bad/unknown_material.toml",
    ] {
        seeds.push(Case {
            files: vec![("scenes/scene.toml".into(), asset(name))],
        });
    }
    seeds
}

// ---------------------------------------------------------------------------------------------
// Mutations.

const INTERESTING_NUMBERS: &[&str] = &[
    "0",
    "1",
    "-1",
    "2",
    "3",
    "-2",
    "4",
    "7",
    "255",
    "256",
    "1024",
    "1025",
    "65535",
    "65536",
    "2147483647",
    "2147483648",
    "-2147483649",
    "4294967295",
    "4294967296",
    "9007199254740993",
    "18446744073709551616",
    "1e10",
    "1e39",
    "-1e39",
    "3.4e38",
    "1e-45",
    "1e308",
    "1e309",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "-0",
    "0.5",
    "1.5",
    "100000000",
    "-0.0001",
    "0x10",
    "1e",
    "--1",
    "",
];

const OBJ_WORDS: &[&str] = &[
    "v",
    "vt",
    "vn",
    "vp",
    "f",
    "l",
    "p",
    "o",
    "g",
    "s",
    "usemtl",
    "mtllib",
    "newmtl",
    "Kd",
    "Ka",
    "Ks",
    "Ke",
    "Ns",
    "Ni",
    "d",
    "Tr",
    "illum",
    "map_Kd",
    "map_Ks",
    "map_Bump",
    "bump",
    "-s",
    "#",
    "\\",
    "/",
    "//",
    "checker.png",
    "shapes.mtl",
    "scene.obj",
    "missing.mtl",
    "../scene.obj",
    "/",
    ".",
];

const TOML_WORDS: &[&str] = &[
    "[[objects]]",
    "[[lights]]",
    "[[materials]]",
    "[camera]",
    "[animation]",
    "mesh",
    "sequence",
    "plane",
    "box",
    "sphere",
    "segments",
    "rings",
    "subdivisions",
    "radius",
    "size",
    "pattern",
    "frame_rate",
    "start_time",
    "material",
    "translate",
    "rotate",
    "scale",
    "time",
    "value",
    "eye",
    "target",
    "up",
    "fov_degrees",
    "width",
    "height",
    "kind",
    "position",
    "direction",
    "intensity",
    "range",
    "inner_cone_degrees",
    "outer_cone_degrees",
    "texture",
    "mirror",
    "start",
    "end",
    "\"point\"",
    "\"spot\"",
    "\"../obj/shapes.obj\"",
    "\"../gltf/animated.gltf\"",
    "\"../obj/frames/frame_%03d.obj\"",
    "\"../obj/checker.png\"",
    "\"scene.toml\"",
    "\"missing.obj\"",
    "\"../obj/frames/frame_%d.obj\"",
    "=",
    "{",
    "}",
    "[",
    "]",
    ",",
    "[{ time = 0, value = [0, 0, 0] }, { time = 1, value = [1, 2, 3] }]",
];

fn pick<'a, T>(rng: &mut StdRng, items: &'a [T]) -> &'a T {
    &items[rng.random_range(0..items.len())]
}

/// Byte ranges of number-like tokens in `text`.
fn number_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut i = 0;
    while i < text.len() {
        let starts = text[i].is_ascii_digit()
            || (text[i] == b'-' && text.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !text[i - 1].is_ascii_alphanumeric()) {
            let start = i;
            i += 1;
            while i < text.len() && (text[i].is_ascii_digit() || b".eE-+".contains(&text[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    spans
}

fn line_spans(text: &[u8]) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut start = 0;
    for (i, &b) in text.iter().enumerate() {
        if b == b'\n' {
            spans.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < text.len() {
        spans.push((start, text.len()));
    }
    spans
}

/// Keeps mutants small enough that a million of them run in minutes.
const MAX_FILE_BYTES: usize = 64 << 10;

fn mutate_bytes(rng: &mut StdRng, bytes: &mut Vec<u8>) {
    match rng.random_range(0..6) {
        0 if !bytes.is_empty() => {
            let i = rng.random_range(0..bytes.len());
            bytes[i] ^= 1 << rng.random_range(0..8);
        }
        1 if !bytes.is_empty() => {
            let i = rng.random_range(0..bytes.len());
            bytes[i] = *pick(
                rng,
                &[0u8, 0xff, 0x7f, 0x80, b'\n', b' ', b'"', b'\\', b'/'],
            );
        }
        2 if !bytes.is_empty() => {
            let cut = rng.random_range(0..bytes.len());
            bytes.truncate(cut);
        }
        3 if bytes.len() >= 4 => {
            // An interesting 32-bit word (float or integer) at an aligned offset.
            let i = rng.random_range(0..bytes.len() / 4) * 4;
            let word: u32 = *pick(
                rng,
                &[
                    0,
                    1,
                    u32::MAX,
                    0x7fff_ffff,
                    0x8000_0000,
                    0x7fc0_0000,
                    0x7f80_0000,
                    0xff80_0000,
                    0x0000_ffff,
                    0x3f80_0000,
                    0x7f7f_ffff,
                    0x0000_0001,
                ],
            );
            bytes[i..i + 4].copy_from_slice(&word.to_le_bytes());
        }
        4 if !bytes.is_empty() => {
            let start = rng.random_range(0..bytes.len());
            let end = (start + rng.random_range(1..64)).min(bytes.len());
            bytes.drain(start..end);
        }
        _ => {
            let i = rng.random_range(0..=bytes.len());
            let byte = rng.random();
            bytes.insert(i, byte);
        }
    }
}

fn mutate_text(rng: &mut StdRng, bytes: &mut Vec<u8>, words: &[&str], donor: &[u8]) {
    match rng.random_range(0..9) {
        0 | 1 => {
            let spans = number_spans(bytes);
            if !spans.is_empty() {
                let (start, end) = *pick(rng, &spans);
                bytes.splice(start..end, pick(rng, INTERESTING_NUMBERS).bytes());
                return;
            }
            mutate_bytes(rng, bytes);
        }
        2 | 3 => {
            let lines = line_spans(bytes);
            if lines.is_empty() {
                bytes.extend_from_slice(pick(rng, words).as_bytes());
                return;
            }
            let (start, end) = *pick(rng, &lines);
            match rng.random_range(0..4) {
                0 => {
                    bytes.drain(start..end);
                }
                1 => {
                    let line = bytes[start..end].to_vec();
                    // Many copies probe the allocation bound with large inputs.
                    let copies = *pick(rng, &[1usize, 2, 5, 50, 2000]);
                    let at = line_spans(bytes)
                        .get(rng.random_range(0..lines.len()))
                        .map_or(0, |s| s.0);
                    let repeated = line.repeat(copies.min(MAX_FILE_BYTES / line.len().max(1)));
                    bytes.splice(at..at, repeated);
                }
                2 => {
                    let (other_start, other_end) = *pick(rng, &lines);
                    if other_start >= end {
                        let (a, b) = (
                            bytes[start..end].to_vec(),
                            bytes[other_start..other_end].to_vec(),
                        );
                        bytes.splice(other_start..other_end, a);
                        bytes.splice(start..end, b);
                    }
                }
                _ => {
                    // A line from another corpus entry (splice).
                    let donor_lines = line_spans(donor);
                    if !donor_lines.is_empty() {
                        let (ds, de) = *pick(rng, &donor_lines);
                        let mut line = donor[ds..de].to_vec();
                        if line.last() != Some(&b'\n') {
                            line.push(b'\n');
                        }
                        bytes.splice(start..start, line);
                    }
                }
            }
        }
        4 | 5 => {
            // A keyword, with a few numbers, as a new line or inside one.
            let mut insert = pick(rng, words).to_string();
            for _ in 0..rng.random_range(0..5) {
                insert.push(' ');
                insert.push_str(pick::<&str>(rng, INTERESTING_NUMBERS));
            }
            let lines = line_spans(bytes);
            let at = if rng.random_bool(0.7) {
                lines
                    .get(rng.random_range(0..=lines.len()))
                    .map_or(bytes.len(), |s| s.0)
            } else {
                rng.random_range(0..=bytes.len())
            };
            insert.push(if rng.random_bool(0.8) { '\n' } else { ' ' });
            bytes.splice(at..at, insert.bytes());
        }
        6 => {
            // A face (or index list) corner with slashes and odd indices.
            let corner = format!(
                "{}/{}/{}",
                pick(rng, INTERESTING_NUMBERS),
                pick(rng, &["", "1", "-1", "0", "99"]),
                pick(rng, &["", "1", "-1", "0", "99"])
            );
            // Sometimes thousands of them: the longest fans probe the allocation bound.
            let copies = *pick(rng, &[1usize, 1, 1, 3, 30000]);
            let at = rng.random_range(0..=bytes.len());
            let corners = format!(" {corner}").repeat(copies);
            bytes.splice(at..at, corners.bytes().take(MAX_FILE_BYTES));
        }
        _ => mutate_bytes(rng, bytes),
    }
}

fn random_json_number(rng: &mut StdRng) -> serde_json::Value {
    let choices: [serde_json::Value; 19] = [
        100_000_000.into(),
        16_777_216.into(),
        1_000_001.into(),
        0.into(),
        1.into(),
        (-1).into(),
        2.into(),
        3.into(),
        4.into(),
        255.into(),
        65535.into(),
        4294967295u64.into(),
        4294967296u64.into(),
        u64::MAX.into(),
        i64::MIN.into(),
        0.5.into(),
        (-0.5).into(),
        1e30.into(),
        3.4e38.into(),
    ];
    pick(rng, &choices).clone()
}

/// Walks to a random node of `value` and changes it.
fn mutate_json(rng: &mut StdRng, value: &mut serde_json::Value, donor: &serde_json::Value) {
    use serde_json::Value;
    // A JSON pointer to a random node, chosen on a shared borrow, then changed in place.
    let mut pointer = String::new();
    let mut node = &*value;
    for _ in 0..rng.random_range(0..8) {
        let next = match node {
            Value::Object(map) if !map.is_empty() => {
                let (key, child) = map.iter().nth(rng.random_range(0..map.len())).unwrap();
                pointer.push('/');
                pointer.push_str(&key.replace('~', "~0").replace('/', "~1"));
                child
            }
            Value::Array(items) if !items.is_empty() => {
                let i = rng.random_range(0..items.len());
                pointer.push_str(&format!("/{i}"));
                &items[i]
            }
            _ => break,
        };
        node = next;
    }
    let node = value.pointer_mut(&pointer).unwrap();
    match node {
        Value::Number(_) => *node = random_json_number(rng),
        Value::Object(map) if !map.is_empty() && rng.random_bool(0.5) => {
            let key = map
                .keys()
                .nth(rng.random_range(0..map.len()))
                .unwrap()
                .clone();
            map.remove(&key);
        }
        Value::Array(items) if !items.is_empty() => {
            let i = rng.random_range(0..items.len());
            match rng.random_range(0..3) {
                0 => {
                    items.remove(i);
                }
                1 => {
                    let copy = items[i].clone();
                    for _ in 0..*pick(rng, &[1usize, 1, 3, 40]) {
                        items.push(copy.clone());
                    }
                }
                _ => items[i] = random_json_number(rng),
            }
        }
        Value::String(text) => {
            *text = pick(
                rng,
                &[
                    "scene.bin",
                    "missing.bin",
                    "data:application/octet-stream;base64,AAAA",
                    "data:,",
                    "SCALAR",
                    "VEC3",
                    "MAT4",
                    "POSITION",
                    "KHR_draco_mesh_compression",
                    "../scene.gltf",
                    "%zz",
                    "checker.png",
                    "",
                    "CUBICSPLINE",
                    "STEP",
                    "weights",
                    "translation",
                ],
            )
            .to_string();
        }
        other => {
            // Replace with a subtree of the donor, or a number.
            *other = if rng.random_bool(0.5) {
                donor.clone()
            } else {
                random_json_number(rng)
            };
        }
    }
}

fn gltf_json_and_bin(glb_bytes: &[u8]) -> Option<(Vec<u8>, Option<Vec<u8>>)> {
    let json_len = u32::from_le_bytes(glb_bytes.get(12..16)?.try_into().ok()?) as usize;
    let json = glb_bytes.get(20..20 + json_len)?.to_vec();
    let rest = &glb_bytes[20 + json_len..];
    let bin = rest
        .get(0..4)
        .map(|l| u32::from_le_bytes(l.try_into().unwrap()) as usize)
        .and_then(|len| rest.get(8..8 + len))
        .map(<[u8]>::to_vec);
    Some((json, bin))
}

fn mutate_file(rng: &mut StdRng, name: &str, bytes: &mut Vec<u8>, donor: &[u8]) {
    let extension = Path::new(name)
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("");
    match extension {
        "obj" | "mtl" => mutate_text(rng, bytes, OBJ_WORDS, donor),
        "toml" => mutate_text(rng, bytes, TOML_WORDS, donor),
        "gltf" => match serde_json::from_slice::<serde_json::Value>(bytes) {
            Ok(mut json) if rng.random_bool(0.85) => {
                let donor = serde_json::from_slice(donor).unwrap_or(serde_json::Value::Null);
                mutate_json(rng, &mut json, &donor);
                *bytes = serde_json::to_vec_pretty(&json).unwrap();
            }
            _ => mutate_text(
                rng,
                bytes,
                &["{", "}", "[", "]", ",", ":", "\"uri\"", "\"buffer\""],
                donor,
            ),
        },
        "glb" => match gltf_json_and_bin(bytes) {
            Some((json, bin)) if rng.random_bool(0.85) => {
                let mut json_bytes = json;
                let mut bin = bin;
                if rng.random_bool(0.7) || bin.is_none() {
                    mutate_file(rng, "x.gltf", &mut json_bytes, &[]);
                } else if let Some(bin) = bin.as_mut() {
                    mutate_bytes(rng, bin);
                }
                *bytes = glb(&json_bytes, bin.as_deref());
            }
            _ => mutate_bytes(rng, bytes),
        },
        _ => mutate_bytes(rng, bytes),
    }
    bytes.truncate(MAX_FILE_BYTES);
}

fn mutate(rng: &mut StdRng, case: &Case, donor: &Case) -> Case {
    let mut case = case.clone();
    for _ in 0..*pick(rng, &[1usize, 1, 1, 2, 2, 3, 4, 8]) {
        // Mostly the scene file; sometimes the files it refers to.
        let index = if rng.random_bool(0.7) {
            0
        } else {
            rng.random_range(0..case.files.len())
        };
        let donor_bytes = donor
            .files
            .iter()
            .find(|(n, _)| n == &case.files[index].0)
            .or(donor.files.first())
            .map_or(&[][..], |(_, b)| b.as_slice())
            .to_vec();
        let (name, bytes) = &mut case.files[index];
        mutate_file(rng, name, bytes, &donor_bytes);
    }
    case
}

// ---------------------------------------------------------------------------------------------
// The harness.

/// What went wrong with one case.
#[derive(Debug)]
enum Finding {
    Panic(String),
    OverAllocation { peak: usize, bound: usize },
    Slow(Duration),
}

impl std::fmt::Display for Finding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Finding::Panic(message) => write!(f, "panic: {message}"),
            Finding::OverAllocation { peak, bound } => {
                write!(
                    f,
                    "allocated {peak} bytes at peak, over the bound of {bound}"
                )
            }
            Finding::Slow(elapsed) => write!(f, "took {elapsed:?}, over {TIME_LIMIT:?}"),
        }
    }
}

/// What one case did, for growing the corpus and for the report.
struct Outcome {
    signature: String,
    peak: usize,
    elapsed: Duration,
    finding: Option<Finding>,
}

/// Aborts the process when one load runs past [`TIME_LIMIT`] (a hang cannot be interrupted
/// otherwise); the case stays in the scratch folder.
struct Watchdog {
    epoch: Instant,
    /// Milliseconds since `epoch` when the running load started; 0 while none runs.
    started_ms: Arc<AtomicU64>,
}

impl Watchdog {
    fn new(folder: PathBuf) -> Watchdog {
        let epoch = Instant::now();
        let started_ms = Arc::new(AtomicU64::new(0));
        let watched = Arc::clone(&started_ms);
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(200));
            let started = watched.load(Ordering::Relaxed);
            let now = epoch.elapsed().as_millis() as u64;
            if started != 0 && now.saturating_sub(started) > TIME_LIMIT.as_millis() as u64 {
                eprintln!(
                    "fuzz: a load ran past {TIME_LIMIT:?}: the case is in {}",
                    folder.display()
                );
                std::process::abort();
            }
        });
        Watchdog { epoch, started_ms }
    }

    fn arm(&self) {
        let now = self.epoch.elapsed().as_millis() as u64;
        self.started_ms.store(now.max(1), Ordering::Relaxed);
    }

    fn disarm(&self) {
        self.started_ms.store(0, Ordering::Relaxed);
    }
}

fn signature(result: &Result<Scene, gridrt::scene::SceneError>, folder: &Path) -> String {
    let text = match result {
        Ok(scene) => format!(
            "ok {} tris~2^{} warnings {}",
            scene.materials.len().min(4),
            usize::BITS - scene.triangle_count().leading_zeros(),
            scene.warnings.len().min(4)
        ),
        Err(error) => error.to_string().replace(&folder.display().to_string(), ""),
    };
    text.chars()
        .map(|c| if c.is_ascii_digit() { '#' } else { c })
        .take(72)
        .collect()
}

fn run_case(case: &Case, scratch: &mut Scratch, watchdog: &Watchdog) -> Outcome {
    scratch.write(case);
    let folder = scratch.folder.as_path();
    let path = folder.join(&case.files[0].0);
    PANIC.with(|p| p.borrow_mut().take());
    let start = Instant::now();
    watchdog.arm();
    LOADING.with(|l| l.set(true));
    let (result, peak) = measure_peak(|| Scene::load(&path));
    LOADING.with(|l| l.set(false));
    watchdog.disarm();
    let elapsed = start.elapsed();
    let procedural = if path.extension().is_some_and(|e| e == "toml") {
        MAX_PROCEDURAL_TRIANGLES * BYTES_PER_PROCEDURAL_TRIANGLE
    } else {
        0
    };
    let bound = ALLOCATION_MULTIPLE * case.bytes() + ALLOCATION_SLACK + procedural;
    let finding = if let Some(panic) = PANIC.with(|p| p.borrow_mut().take()) {
        Some(Finding::Panic(panic))
    } else if peak > bound {
        Some(Finding::OverAllocation { peak, bound })
    } else if elapsed > TIME_LIMIT {
        Some(Finding::Slow(elapsed))
    } else {
        None
    };
    let signature = signature(&result, folder);
    drop(result);
    Outcome {
        signature,
        peak,
        elapsed,
        finding,
    }
}

/// Where cases are written: a RAM-backed folder where there is one (disk-backed temp folders
/// made the loop twenty times slower on a busy disk).
fn scratch_root() -> PathBuf {
    let shm = Path::new("/dev/shm");
    if shm.is_dir() {
        shm.to_path_buf()
    } else {
        std::env::temp_dir()
    }
}

fn scratch_folder(loader: Loader, seed: u64) -> PathBuf {
    scratch_root().join(format!(
        "gridrt-fuzz-{}-{}-{seed}",
        loader.name(),
        std::process::id()
    ))
}

struct Report {
    execs: u64,
    /// Each failing case's folder, with what it did.
    findings: Vec<String>,
    /// Largest peak / input bytes over cases of at least 16 KiB (where fixed costs fade).
    max_peak_ratio: f64,
    max_peak: usize,
    slowest: Duration,
    corpus: usize,
}

fn fuzz(loader: Loader, seed: u64, execs: u64) -> Report {
    install_panic_hook();
    let mut scratch = Scratch::new(scratch_folder(loader, seed));
    let watchdog = Watchdog::new(scratch.folder.clone());
    let mut rng = StdRng::seed_from_u64(seed ^ (loader as u64) << 32);
    let seeds = match loader {
        Loader::Obj => obj_seeds(),
        Loader::Gltf => gltf_seeds(),
        Loader::Toml => toml_seeds(),
    };
    let mut corpus = seeds.clone();
    let mut seen = HashSet::new();
    let mut report = Report {
        execs: 0,
        findings: Vec::new(),
        max_peak_ratio: 0.0,
        max_peak: 0,
        slowest: Duration::ZERO,
        corpus: 0,
    };
    const MAX_CORPUS: usize = 2000;
    for exec in 0..execs {
        // Half the parents are seeds: most mutants are malformed, and a corpus of them alone
        // would rarely reach deep into a well-formed file.
        let parent = if rng.random_bool(0.5) {
            &seeds[rng.random_range(0..seeds.len())]
        } else {
            &corpus[rng.random_range(0..corpus.len())]
        };
        let donor = &corpus[rng.random_range(0..corpus.len())];
        let case = if (exec as usize) < corpus.len() {
            corpus[exec as usize].clone()
        } else {
            mutate(&mut rng, parent, donor)
        };
        let outcome = run_case(&case, &mut scratch, &watchdog);
        report.execs += 1;
        if report.execs % 100_000 == 0 {
            eprintln!(
                "fuzz {}: {} execs, {} findings, corpus {}",
                loader.name(),
                report.execs,
                report.findings.len(),
                corpus.len()
            );
        }
        report.slowest = report.slowest.max(outcome.elapsed);
        report.max_peak = report.max_peak.max(outcome.peak);
        if case.bytes() >= 16 << 10 {
            let ratio = outcome.peak as f64 / case.bytes() as f64;
            report.max_peak_ratio = report.max_peak_ratio.max(ratio);
        }
        if let Some(finding) = outcome.finding {
            let kept = Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("target/fuzz-failures")
                .join(format!("{}-{seed}-{exec}", loader.name()));
            case.write(&kept);
            eprintln!(
                "fuzz {}: exec {exec}: {finding}; case kept in {}",
                loader.name(),
                kept.display()
            );
            report
                .findings
                .push(format!("{}: {finding}", kept.display()));
            continue;
        }
        if seen.insert(outcome.signature) {
            if corpus.len() < MAX_CORPUS {
                corpus.push(case);
            } else {
                let replaced = rng.random_range(0..corpus.len());
                corpus[replaced] = case;
            }
        }
    }
    report.corpus = corpus.len();
    report
}

fn check(loader: Loader, execs: u64) {
    let seed: u64 = std::env::var("GRIDRT_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let start = Instant::now();
    let report = fuzz(loader, seed, execs);
    eprintln!(
        "fuzz {}: {} execs in {:.1?} (seed {seed}), {} findings, corpus {}, slowest load {:.1?}, largest peak {} KiB, peak/input at most {:.0}x (inputs over 16 KiB)",
        loader.name(),
        report.execs,
        start.elapsed(),
        report.findings.len(),
        report.corpus,
        report.slowest,
        report.max_peak >> 10,
        report.max_peak_ratio
    );
    assert!(
        report.findings.is_empty(),
        "{} findings:\n{}",
        report.findings.len(),
        report.findings.join("\n")
    );
}

fn long_execs() -> u64 {
    std::env::var("GRIDRT_FUZZ_EXECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1_000_000)
}

#[test]
fn fuzz_obj_short() {
    check(Loader::Obj, SHORT_EXECS);
}

#[test]
fn fuzz_gltf_short() {
    check(Loader::Gltf, SHORT_EXECS);
}

#[test]
fn fuzz_toml_short() {
    check(Loader::Toml, SHORT_EXECS);
}

/// Long run: `GRIDRT_FUZZ_EXECS=1000000 nice -n 10 cargo test --release --test fuzz_loaders -- --ignored --nocapture fuzz_obj_long`.
#[test]
#[ignore = "long fuzz run; GRIDRT_FUZZ_EXECS sets the executions"]
fn fuzz_obj_long() {
    check(Loader::Obj, long_execs());
}

/// Long run: `GRIDRT_FUZZ_EXECS=1000000 nice -n 10 cargo test --release --test fuzz_loaders -- --ignored --nocapture fuzz_gltf_long`.
#[test]
#[ignore = "long fuzz run; GRIDRT_FUZZ_EXECS sets the executions"]
fn fuzz_gltf_long() {
    check(Loader::Gltf, long_execs());
}

/// Long run: `GRIDRT_FUZZ_EXECS=1000000 nice -n 10 cargo test --release --test fuzz_loaders -- --ignored --nocapture fuzz_toml_long`.
#[test]
#[ignore = "long fuzz run; GRIDRT_FUZZ_EXECS sets the executions"]
fn fuzz_toml_long() {
    check(Loader::Toml, long_execs());
}

/// Every case kept in tests/fuzz_regressions/ loads without panic, within time and within the
/// allocation bound.
#[test]
fn fuzz_regressions_replay() {
    install_panic_hook();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions");
    let mut scratch =
        Scratch::new(scratch_root().join(format!("gridrt-fuzz-replay-{}", std::process::id())));
    let watchdog = Watchdog::new(scratch.folder.clone());
    let mut replayed = 0;
    for loader in ["obj", "gltf", "toml"] {
        let Ok(entries) = std::fs::read_dir(root.join(loader)) else {
            continue;
        };
        let mut cases: Vec<PathBuf> = entries
            .map(|e| e.unwrap().path())
            .filter(|p| p.is_dir())
            .collect();
        cases.sort();
        for case_dir in cases {
            let case = Case::read(&case_dir);
            let outcome = run_case(&case, &mut scratch, &watchdog);
            eprintln!(
                "{}: peak {} KiB, {:.1?}: {}",
                case_dir.display(),
                outcome.peak >> 10,
                outcome.elapsed,
                outcome.signature
            );
            if let Some(finding) = outcome.finding {
                panic!("{}: {finding} ({})", case_dir.display(), outcome.signature);
            }
            replayed += 1;
        }
    }
    eprintln!("replayed {replayed} fuzz regression cases");
}
