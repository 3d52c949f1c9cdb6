//! OBJ + MTL loading (through `tobj`) and OBJ frame sequences.
//!
//! Mapping of MTL statements: `Kd` → base colour, `map_Kd` → texture (relative to the OBJ's
//! folder), `Ks`/`Ns` → Phong highlight, `Ke` → emission, `illum 3`/`5` → mirror with
//! reflectance `Ks` (white if `Ks` is black), `illum 4`/`6`/`7` or `d < 1` (`Tr` = 1 - `d`) →
//! transmission `1 - d` (1 when `d` is 1) with `Ni` as index of refraction. OBJ has no
//! culling information, so materials are double-sided. OBJ texture coordinates have v up;
//! they are stored flipped (`1 - v`) so that v = 0 is the top image row, as in glTF.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use crate::scene::animation::{PaletteSource, RigNode};
use crate::scene::builder::{append_checked, SceneBuilder, Timing, DEFAULT_FRAME_RATE};
use crate::scene::error::{absolute, readable_file, SceneError, SceneWarning, SourceLocation};
use crate::scene::geometry::{Geometry, MeshData};
use crate::scene::material::Material;
use crate::scene::{Scene, Sequence};

/// A printf-style frame pattern split around its `%d` / `%0Nd` field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct FramePattern {
    prefix: String,
    width: usize,
    suffix: String,
}

impl FramePattern {
    /// The path of frame `index`.
    pub fn path(&self, index: usize) -> PathBuf {
        PathBuf::from(format!(
            "{}{:0width$}{}",
            self.prefix,
            index,
            self.suffix,
            width = self.width
        ))
    }

    /// The lowest-numbered existing frame file after `index`, if the pattern's folder holds
    /// one (patterns with a folder after the number are not searched).
    fn first_file_after(&self, index: usize) -> Option<(usize, PathBuf)> {
        if self.suffix.contains(['/', std::path::MAIN_SEPARATOR]) {
            return None;
        }
        let prefix = Path::new(&self.prefix);
        let (folder, name_prefix) = if self.prefix.ends_with(['/', std::path::MAIN_SEPARATOR]) {
            (prefix, "")
        } else {
            (
                prefix.parent().unwrap_or(Path::new("")),
                prefix.file_name()?.to_str()?,
            )
        };
        let folder = if folder.as_os_str().is_empty() {
            Path::new(".")
        } else {
            folder
        };
        std::fs::read_dir(folder)
            .ok()?
            .filter_map(|entry| {
                let name = entry.ok()?.file_name().into_string().ok()?;
                let number = name.strip_prefix(name_prefix)?.strip_suffix(&self.suffix)?;
                if number.is_empty() || !number.bytes().all(|b| b.is_ascii_digit()) {
                    return None;
                }
                let frame: usize = number.parse().ok()?;
                let path = self.path(frame);
                (frame > index && path.file_name()?.to_str()? == name && path.is_file())
                    .then_some((frame, path))
            })
            .min_by_key(|(frame, _)| *frame)
    }
}

/// Splits `path` at its first `%d` or `%0Nd`, if it has one.
pub(crate) fn frame_pattern(path: &str) -> Option<FramePattern> {
    let start = path.find('%')?;
    let rest = &path[start + 1..];
    let digits = rest.bytes().take_while(u8::is_ascii_digit).count();
    if rest.as_bytes().get(digits) != Some(&b'd') {
        return None;
    }
    // Wider than any frame number (u64 has 20 digits) is no pattern; `format!` panics on
    // widths past u16::MAX.
    const MAX_WIDTH: usize = 20;
    let width = if digits == 0 {
        0
    } else {
        rest[..digits].parse().ok().filter(|&w| w <= MAX_WIDTH)?
    };
    Some(FramePattern {
        prefix: path[..start].to_string(),
        width,
        suffix: rest[digits + 1..].to_string(),
    })
}

/// Loads one OBJ file as a scene.
pub(crate) fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let mut builder = SceneBuilder::default();
    let slot = add_static_node(&mut builder);
    for mesh in read_obj(&mut builder, path, slot, None)? {
        builder.add_mesh(mesh, path)?;
    }
    builder.finish(path, no_timing())
}

/// Loads an OBJ frame sequence (`frame_%03d.obj`) as a scene at the default frame rate.
pub(crate) fn load_sequence_scene(pattern: &Path) -> Result<Scene, SceneError> {
    let mut builder = SceneBuilder::default();
    let slot = add_static_node(&mut builder);
    let sequence = read_sequence(&mut builder, pattern, slot, None, DEFAULT_FRAME_RATE, 0.0)?;
    builder.sequences.push(sequence);
    builder.finish(pattern, no_timing())
}

fn no_timing() -> Timing {
    Timing {
        start: None,
        end: None,
        frame_rate: None,
    }
}

fn add_static_node(builder: &mut SceneBuilder) -> u32 {
    let node = builder.rig.add_node(RigNode::identity(None));
    builder.rig.add_palette(PaletteSource::Node(node))
}

/// Reads every frame of the sequence `pattern` (frames numbered from 0, or from 1 when there
/// is no frame 0, up to the first missing number).
pub(crate) fn read_sequence(
    builder: &mut SceneBuilder,
    pattern: &Path,
    slot: u32,
    material_override: Option<u32>,
    frame_rate: f32,
    start_time: f32,
) -> Result<Sequence, SceneError> {
    let text = pattern.to_str().unwrap_or_default();
    let Some(frames) = frame_pattern(text) else {
        return Err(SceneError::UnknownFormat {
            path: pattern.to_path_buf(),
        });
    };
    if !(frame_rate.is_finite() && frame_rate > 0.0) {
        return Err(SceneError::Invalid {
            at: SourceLocation::file(pattern),
            field: "frame_rate".into(),
            reason: "must be a positive number".into(),
        });
    }
    let first = if frames.path(0).is_file() { 0 } else { 1 };
    if !frames.path(first).is_file() {
        if let Some((later, path)) = frames.first_file_after(first) {
            return Err(SceneError::Invalid {
                at: SourceLocation::file(pattern),
                field: "sequence".into(),
                reason: format!(
                    "frames are numbered from 0 or 1, but the first frame found is {later} ({})",
                    path.display()
                ),
            });
        }
    }
    let mut geometries = Vec::new();
    let mut index = first;
    loop {
        let path = frames.path(index);
        if !path.is_file() && !geometries.is_empty() {
            break;
        }
        let mut geometry = Geometry::default();
        for mesh in read_obj(builder, &path, slot, material_override)? {
            append_checked(&mut geometry, mesh, &path, &mut builder.warnings)?;
        }
        geometries.push(geometry);
        index += 1;
    }
    // Frames past a gap would be dropped without a word: a missing frame is an error.
    if let Some((later, path)) = frames.first_file_after(index) {
        return Err(SceneError::Invalid {
            at: SourceLocation::file(pattern),
            field: "sequence".into(),
            reason: format!(
                "frame {index} ({}) is missing, but frame {later} ({}) exists; frames {first}..={} were found",
                frames.path(index).display(),
                path.display(),
                index - 1
            ),
        });
    }
    Ok(Sequence {
        frames: geometries,
        frame_rate,
        start_time,
    })
}

/// Reads an OBJ file (and its MTL libraries) into meshes bound rigidly to palette `slot`.
/// Materials are added to `builder`; `material_override` replaces them all when given.
pub(crate) fn read_obj(
    builder: &mut SceneBuilder,
    path: &Path,
    slot: u32,
    material_override: Option<u32>,
) -> Result<Vec<MeshData>, SceneError> {
    // OBJ separates by any whitespace, but tobj splits `usemtl` and `mtllib` at a space.
    let text = read_text(path)?.replace('\t', " ");
    let folder = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let options = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // tobj reports neither which MTL failed nor where: remember each library here to say so.
    let libraries: RefCell<Vec<Library>> = RefCell::new(Vec::new());
    let load_library = |library: &Path| {
        let full = folder.join(library);
        // A library named again is read once: tobj would append its materials again, so a
        // short OBJ naming a large library many times would take memory without bound.
        if let Some(seen) = libraries.borrow().iter().find(|l| l.path == full) {
            return match seen.outcome {
                Ok(_) => Ok((Vec::new(), Default::default())),
                Err(LibraryProblem::Unreadable(_)) => Err(tobj::LoadError::OpenFileFailed),
                Err(LibraryProblem::Malformed(_)) => Err(tobj::LoadError::MaterialParseError),
            };
        }
        let loaded = read_library(&full).and_then(|text| {
            tobj::load_mtl_buf(&mut text.as_bytes())
                .map_err(|error| LibraryProblem::Malformed((0, error.to_string())))
        });
        let (outcome, returned) = match loaded {
            Ok(loaded) => (Ok(loaded.0.len()), Ok(loaded)),
            Err(problem) => {
                let error = match problem {
                    LibraryProblem::Unreadable(_) => tobj::LoadError::OpenFileFailed,
                    LibraryProblem::Malformed(_) => tobj::LoadError::MaterialParseError,
                };
                (Err(problem), Err(error))
            }
        };
        libraries.borrow_mut().push(Library {
            reference: library.to_string_lossy().into_owned(),
            path: full,
            outcome,
        });
        returned
    };
    let result = tobj::load_obj_buf(&mut text.as_bytes(), &options, |library| {
        // `mtllib a.mtl b.mtl` names two libraries (a name with spaces is tried first).
        let named = library.to_str().unwrap_or_default();
        if folder.join(library).is_file() || named.split_whitespace().nth(1).is_none() {
            return load_library(library);
        }
        let mut merged: Option<tobj::MTLLoadResult> = None;
        for part in named.split_whitespace() {
            let loaded = load_library(Path::new(part));
            merged = Some(match (merged, loaded) {
                (Some(Ok((mut materials, mut names))), Ok((more, more_names))) => {
                    let offset = materials.len();
                    materials.extend(more);
                    names.extend(more_names.into_iter().map(|(n, i)| (n, i + offset)));
                    Ok((materials, names))
                }
                (Some(Ok(kept)), Err(_)) => Ok(kept),
                (_, loaded) => loaded,
            });
        }
        merged.unwrap_or(Err(tobj::LoadError::OpenFileFailed))
    });
    let (models, materials) = match result {
        Ok(loaded) => loaded,
        Err(error) => {
            let (line, reason) = locate_obj_error(&text).unwrap_or((0, error.to_string()));
            return Err(SceneError::Parse {
                at: SourceLocation {
                    path: path.to_path_buf(),
                    line: (line > 0).then_some(line),
                    column: None,
                },
                reason,
            });
        }
    };
    // Each library's materials, in order: tobj appends them as it reads the libraries.
    let mut material_sources = Vec::new();
    for library in libraries.into_inner() {
        let line = mtllib_line(&text, &library.reference);
        let at = SourceLocation {
            path: path.to_path_buf(),
            line,
            column: None,
        };
        match library.outcome {
            Ok(count) => material_sources.extend(std::iter::repeat(library.path).take(count)),
            Err(LibraryProblem::Unreadable(error)) => {
                builder.warnings.push(SceneWarning::MaterialLibrary {
                    path: path.to_path_buf(),
                    reason: format!(
                        "{}mtllib {:?} ({}): cannot read file: {error}",
                        line.map_or(String::new(), |l| format!("line {l}: ")),
                        library.reference,
                        absolute(&library.path).display()
                    ),
                })
            }
            Err(LibraryProblem::Malformed((line, reason))) => {
                return Err(SceneError::InReference {
                    at,
                    what: "mtllib".into(),
                    reference: library.reference,
                    source: Box::new(SceneError::Parse {
                        at: SourceLocation {
                            path: library.path,
                            line: (line > 0).then_some(line),
                            column: None,
                        },
                        reason,
                    }),
                });
            }
        }
    }
    let file_materials = materials.unwrap_or_default();
    let material_indices: Vec<u32> = file_materials
        .iter()
        .enumerate()
        .map(|(index, m)| {
            let library = material_sources.get(index).map(PathBuf::as_path);
            let material = material_from_mtl(builder, m, &folder, path, library);
            builder.add_material(material)
        })
        .collect();
    let known: Vec<&str> = file_materials.iter().map(|m| m.name.as_str()).collect();
    for what in silently_dropped(&text, &known) {
        builder.warnings.push(SceneWarning::Ignored {
            path: path.to_path_buf(),
            what,
        });
    }
    let mut meshes = Vec::with_capacity(models.len());
    for model in models {
        let mesh = model.mesh;
        let material = match (material_override, mesh.material_id) {
            (Some(forced), _) => forced,
            (None, Some(id)) if id < material_indices.len() => material_indices[id],
            (None, _) => builder.add_material(Material::fallback()),
        };
        let positions: Vec<[f32; 3]> = mesh
            .positions
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        let vertex_count = positions.len();
        let normals = (mesh.normals.len() == 3 * vertex_count && vertex_count > 0).then(|| {
            mesh.normals
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect()
        });
        let uvs = (mesh.texcoords.len() == 2 * vertex_count && vertex_count > 0).then(|| {
            mesh.texcoords
                .chunks_exact(2)
                .map(|c| [c[0], 1.0 - c[1]])
                .collect()
        });
        if (!mesh.normals.is_empty() && normals.is_none())
            || (!mesh.texcoords.is_empty() && uvs.is_none())
        {
            builder.warnings.push(SceneWarning::Ignored {
                path: path.to_path_buf(),
                what: format!(
                    "normals/texture coordinates of object '{}' (given for only some faces)",
                    model.name
                ),
            });
        }
        let triangles: Vec<[u32; 3]> = mesh
            .indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        // tobj names objects without `o`/`g` "unnamed_object": the file name says more.
        let name = if model.name == "unnamed_object" {
            path.file_name()
                .map_or(model.name, |f| f.to_string_lossy().into_owned())
        } else {
            model.name
        };
        meshes.push(MeshData {
            normals,
            uvs,
            ..MeshData::rigid(name, positions, triangles, material, slot)
        });
    }
    Ok(meshes)
}

/// An MTL library named by an OBJ file, and what became of it.
struct Library {
    /// As written after `mtllib`.
    reference: String,
    path: PathBuf,
    /// The number of materials it holds.
    outcome: Result<usize, LibraryProblem>,
}

enum LibraryProblem {
    Unreadable(std::io::Error),
    /// The 1-based line (0 if unknown) and the reason.
    Malformed((usize, String)),
}

/// Reads an MTL library as text for tobj, checked first: tobj panics on some malformed
/// colours.
fn read_library(path: &Path) -> Result<String, LibraryProblem> {
    let text = readable_file(path)
        .and_then(|()| std::fs::read(path))
        .map_err(LibraryProblem::Unreadable)?;
    let text = String::from_utf8(text)
        .map_err(|_| LibraryProblem::Malformed((0, "text is not valid UTF-8".into())))?;
    let text = expand_single_value_colours(&text);
    match locate_mtl_error(&text) {
        Some(located) => Err(LibraryProblem::Malformed(located)),
        None => Ok(text),
    }
}

/// The 1-based line of the `mtllib` statement naming `library` (alone or among others).
fn mtllib_line(text: &str, library: &str) -> Option<usize> {
    text.lines()
        .position(|line| {
            line.split_once(' ').is_some_and(|(keyword, rest)| {
                keyword == "mtllib"
                    && (rest.trim() == library || rest.split_whitespace().any(|w| w == library))
            })
        })
        .map(|index| index + 1)
}

fn read_text(path: &Path) -> Result<String, SceneError> {
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|error| {
        let valid = error.utf8_error().valid_up_to();
        let line = error.as_bytes()[..valid]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        SceneError::Parse {
            at: SourceLocation::line(path, line),
            reason: "text is not valid UTF-8".into(),
        }
    })
}

/// `library` is the MTL file the material came from, for messages.
fn material_from_mtl(
    builder: &mut SceneBuilder,
    mtl: &tobj::Material,
    folder: &Path,
    obj: &Path,
    library: Option<&Path>,
) -> Material {
    let specular = mtl.specular.unwrap_or([0.0; 3]);
    let transparency = mtl
        .unknown_param
        .get("Tr")
        .and_then(|tr| tr.trim().parse::<f32>().ok())
        .map(|tr| 1.0 - tr);
    let dissolve = mtl.dissolve.or(transparency).unwrap_or(1.0).clamp(0.0, 1.0);
    let illum = mtl.illumination_model.unwrap_or(2);
    let mirror = if matches!(illum, 3 | 5) {
        if specular.iter().all(|&c| c == 0.0) {
            [1.0; 3]
        } else {
            specular
        }
    } else {
        [0.0; 3]
    };
    let transmission = if dissolve < 1.0 {
        1.0 - dissolve
    } else if matches!(illum, 4 | 6 | 7) {
        1.0
    } else {
        0.0
    };
    // Exporters write `Ni 0` for "not set": a transmissive surface needs a positive index.
    let ior = match mtl.optical_density {
        Some(ni) if !(ni.is_finite() && ni > 0.0) => {
            if transmission > 0.0 {
                builder.warnings.push(SceneWarning::Ignored {
                    path: obj.to_path_buf(),
                    what: format!(
                        "Ni {ni} of transparent material '{}'{} (not positive; 1.5 is used)",
                        mtl.name,
                        library.map_or(String::new(), |l| format!(" in {}", l.display()))
                    ),
                });
            }
            1.5
        }
        ni => ni.unwrap_or(1.5),
    };
    // `map_Kd -s 1 1 1 file.png`: options come first, the file name last.
    let texture = mtl.diffuse_texture.as_ref().and_then(|name| {
        let file = if name.starts_with('-') {
            name.split_whitespace().last().unwrap_or(name)
        } else {
            name.as_str()
        };
        let resolved = folder.join(file);
        let described = format!(
            "map_Kd {file:?} ({}) of material '{}'{}",
            absolute(&resolved).display(),
            mtl.name,
            library.map_or(String::new(), |l| format!(" in {}", l.display()))
        );
        builder.texture(resolved, obj, described)
    });
    Material {
        name: mtl.name.clone(),
        base_color: mtl.diffuse.unwrap_or([0.8; 3]),
        texture,
        specular,
        shininess: mtl.shininess.unwrap_or(1.0),
        mirror,
        transmission,
        ior,
        emission: mtl.emissive.unwrap_or([0.0; 3]),
        double_sided: true,
    }
}

/// What tobj drops without a word: faces of fewer than three corners, and `usemtl` of a
/// material no library defines (its faces get the default material); each named by line,
/// an undefined material at its first use only.
fn silently_dropped(text: &str, known_materials: &[&str]) -> Vec<String> {
    let mut dropped = Vec::new();
    let mut undefined: Vec<&str> = Vec::new();
    for (number, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("f") => {
                let corners = words.count();
                if corners < 3 {
                    dropped.push(format!(
                        "face on line {} with {corners} corner(s) (a face needs 3)",
                        number + 1
                    ));
                }
            }
            Some("usemtl") => {
                let name = line.trim_start()["usemtl".len()..].trim();
                if !name.is_empty()
                    && !known_materials.contains(&name)
                    && !undefined.contains(&name)
                {
                    undefined.push(name);
                    dropped.push(format!(
                        "usemtl '{name}' on line {}: no material library defines it (its faces get the default material)",
                        number + 1
                    ));
                }
            }
            _ => {}
        }
    }
    dropped
}

/// Finds the first line tobj would reject, with a reason (tobj's errors carry neither).
fn locate_obj_error(text: &str) -> Option<(usize, String)> {
    let total_positions = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some("v"))
        .count();
    let total_texcoords = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some("vt"))
        .count();
    let total_normals = text
        .lines()
        .filter(|l| l.split_whitespace().next() == Some("vn"))
        .count();
    let (mut positions, mut texcoords, mut normals) = (0usize, 0usize, 0usize);
    for (number, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let keyword = words.next();
        let values: Vec<&str> = words.collect();
        let problem = match keyword {
            Some("v") => {
                positions += 1;
                check_floats(&values, 3, "vertex position").or_else(|| match values.len() {
                    3 | 6 => check_floats(&values, values.len(), "vertex colour"),
                    4 => match values[3].parse::<f32>() {
                        Ok(w) if w != 0.0 => None,
                        Ok(_) => Some("vertex w component is zero".into()),
                        Err(_) => Some(format!(
                            "vertex w component '{}' is not a number",
                            values[3]
                        )),
                    },
                    count => Some(format!("vertex has {count} values (expected 3, 4 or 6)")),
                })
            }
            Some("vt") => {
                texcoords += 1;
                check_floats(&values, 2, "texture coordinate")
            }
            Some("vn") => {
                normals += 1;
                check_floats(&values, 3, "normal")
            }
            Some("f") => values.iter().find_map(|corner| {
                check_face_corner(
                    corner,
                    [positions, texcoords, normals],
                    [total_positions, total_texcoords, total_normals],
                )
            }),
            Some("usemtl") if values.is_empty() => Some("usemtl needs a material name".into()),
            _ => None,
        };
        if let Some(reason) = problem {
            return Some((number + 1, reason));
        }
    }
    None
}

fn check_floats(values: &[&str], count: usize, what: &str) -> Option<String> {
    if values.len() < count {
        return Some(format!(
            "{what} needs {count} numbers, found {}",
            values.len()
        ));
    }
    values[..count]
        .iter()
        .find(|v| v.parse::<f32>().is_err())
        .map(|bad| format!("{what} component '{bad}' is not a number"))
}

/// Checks one `v/vt/vn` face corner: relative (negative) indices count back from the
/// elements read so far, absolute ones must exist anywhere in the file.
fn check_face_corner(corner: &str, so_far: [usize; 3], totals: [usize; 3]) -> Option<String> {
    const KINDS: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    let parts: Vec<&str> = corner.split('/').collect();
    if parts.len() > 3 || parts[0].is_empty() {
        return Some(format!("face corner '{corner}' is malformed"));
    }
    for (kind, part) in parts.iter().enumerate() {
        if part.is_empty() {
            continue;
        }
        let Ok(index) = part.parse::<isize>() else {
            return Some(format!("face corner '{corner}': '{part}' is not an index"));
        };
        let in_range = match index {
            0 => false,
            i if i < 0 => i.unsigned_abs() <= so_far[kind],
            i => i as usize <= totals[kind],
        };
        if !in_range {
            return Some(format!(
                "face corner '{corner}': {} index {index} is out of range ({} defined)",
                KINDS[kind],
                if index < 0 {
                    so_far[kind]
                } else {
                    totals[kind]
                }
            ));
        }
    }
    None
}

/// MTL allows `Kd r` for `Kd r r r` (likewise Ka, Ks, Ke, Tf); tobj needs all three.
fn expand_single_value_colours(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let mut tokens = line.split_whitespace();
        match (tokens.next(), tokens.next(), tokens.next()) {
            (Some(key @ ("Ka" | "Kd" | "Ks" | "Ke" | "Tf")), Some(value), None)
                if value.parse::<f32>().is_ok() =>
            {
                out.push_str(&format!("{key} {value} {value} {value}"));
            }
            _ => out.push_str(line),
        }
        out.push('\n');
    }
    out
}

/// Finds the first MTL line tobj would reject, with a reason.
fn locate_mtl_error(text: &str) -> Option<(usize, String)> {
    for (number, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let keyword = words.next();
        let values: Vec<&str> = words.collect();
        let problem = match keyword {
            Some("newmtl") if values.is_empty() => Some("newmtl needs a name".to_string()),
            Some(colour @ ("Ka" | "Kd" | "Ks" | "Ke")) => check_floats(&values, 3, colour),
            Some(scalar @ ("Ns" | "Ni" | "d")) => check_floats(&values, 1, scalar),
            Some("illum") => match values.first().map(|v| v.parse::<u8>()) {
                Some(Ok(_)) => None,
                _ => Some("illum needs an illumination model number 0-10".into()),
            },
            Some(
                map @ ("map_Ka" | "map_Kd" | "map_Ks" | "map_Bump" | "map_bump" | "bump" | "map_Ns"
                | "map_d"),
            ) if values.is_empty() => Some(format!("{map} needs a file name")),
            _ => None,
        };
        if let Some(reason) = problem {
            return Some((number + 1, reason));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_patterns_are_recognised() {
        let pattern = frame_pattern("frames/frame_%03d.obj").unwrap();
        assert_eq!(pattern.path(7), PathBuf::from("frames/frame_007.obj"));
        assert_eq!(
            frame_pattern("f%d.obj").unwrap().path(12),
            PathBuf::from("f12.obj")
        );
        assert_eq!(frame_pattern("plain.obj"), None);
        assert_eq!(frame_pattern("100%.obj"), None);
        assert_eq!(frame_pattern("f%99999999d.obj"), None);
        assert_eq!(
            frame_pattern("f%020d.obj").unwrap().path(1),
            PathBuf::from("f00000000000000000001.obj")
        );
    }

    #[test]
    fn obj_errors_are_located() {
        let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 x\n";
        assert_eq!(locate_obj_error(text).unwrap().0, 5);
        let text = "v 0 0 0\nvn 0 0 1\nf 1//1 1//1 -4//1\n";
        let (line, reason) = locate_obj_error(text).unwrap();
        assert_eq!(line, 3);
        assert!(reason.contains("out of range"), "{reason}");
        assert_eq!(locate_obj_error("v 1 two 3\n").unwrap().0, 1);
        assert_eq!(locate_obj_error("v 1 2 3\nf 1 1 1\n"), None);
    }

    #[test]
    fn mtl_errors_are_located() {
        let text = "newmtl a\nKd 1 1 1\nNs high\n";
        assert_eq!(
            locate_mtl_error(text).unwrap(),
            (3, "Ns component 'high' is not a number".into())
        );
    }
}
