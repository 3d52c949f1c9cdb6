//! WGSL sources, embedded at compile time, with a small `#import` step for `shaders/shared/`.
//!
//! A line `#import "shared/NAME.wgsl"` is replaced by that file's text; each file is included
//! once per composed module, imports may nest, and cycles are an error.

use crate::error::{GpuError, GpuResult};

include!(concat!(env!("OUT_DIR"), "/shader_files.rs"));

/// The raw text of a shader file, by its path relative to `shaders/`.
pub fn shader_file(name: &str) -> Option<&'static str> {
    SHADER_FILES
        .iter()
        .find(|(path, _)| *path == name)
        .map(|(_, text)| *text)
}

/// The stage shaders (every file outside `shared/`), which are whole modules.
pub fn stage_shaders() -> impl Iterator<Item = &'static str> {
    SHADER_FILES
        .iter()
        .map(|(path, _)| *path)
        .filter(|path| !path.starts_with("shared/"))
}

/// A stage shader with its imports resolved.
pub fn compose(name: &str) -> GpuResult<String> {
    let mut out = String::new();
    let mut included = Vec::new();
    compose_into(name, &mut out, &mut included, &mut Vec::new())?;
    Ok(out)
}

fn compose_into(
    name: &str,
    out: &mut String,
    included: &mut Vec<String>,
    stack: &mut Vec<String>,
) -> GpuResult<()> {
    let error = |message: String| GpuError::Shader {
        name: name.to_string(),
        message,
    };
    let text = shader_file(name).ok_or_else(|| error("no such file under shaders/".into()))?;
    stack.push(name.to_string());
    for (line_no, line) in text.lines().enumerate() {
        if let Some(rest) = line.trim_start().strip_prefix("#import") {
            let target = rest.trim().trim_matches('"');
            if target.is_empty() || !rest.trim().starts_with('"') {
                return Err(error(format!(
                    "line {}: expected #import \"shared/NAME.wgsl\"",
                    line_no + 1
                )));
            }
            if stack.iter().any(|s| s == target) {
                return Err(error(format!(
                    "line {}: import cycle: {} -> {target}",
                    line_no + 1,
                    stack.join(" -> ")
                )));
            }
            if !included.iter().any(|s| s == target) {
                included.push(target.to_string());
                out.push_str(&format!("// ---- begin {target}\n"));
                compose_into(target, out, included, stack).map_err(|e| match e {
                    GpuError::Shader { message, .. } => {
                        error(format!("line {}: in {target}: {message}", line_no + 1))
                    }
                    other => other,
                })?;
                out.push_str(&format!("// ---- end {target}\n"));
            }
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    stack.pop();
    Ok(())
}

/// A composed shader parsed and validated by naga: the module and its analysis.
pub struct ValidatedShader {
    /// The composed source.
    pub source: String,
    /// naga's IR.
    pub module: naga::Module,
    /// naga's analysis (per-entry-point global uses).
    pub info: naga::valid::ModuleInfo,
}

/// Whether a stage shader uses subgroup operations: those are named `*_subgroup.wgsl`, are
/// validated with naga's subgroup capability and run only on devices with
/// `wgpu::Features::SUBGROUP`; every other shader is validated without it.
pub fn uses_subgroups(name: &str) -> bool {
    name.ends_with("_subgroup.wgsl")
}

/// Composes, parses and validates a stage shader with naga; needs no GPU.
pub fn validate(name: &str) -> GpuResult<ValidatedShader> {
    let source = compose(name)?;
    let module = naga::front::wgsl::parse_str(&source).map_err(|e| GpuError::Shader {
        name: name.to_string(),
        message: e.emit_to_string_with_path(&source, name),
    })?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        if uses_subgroups(name) {
            naga::valid::Capabilities::default() | naga::valid::Capabilities::SUBGROUP
        } else {
            naga::valid::Capabilities::default()
        },
    )
    .validate(&module)
    .map_err(|e| GpuError::Shader {
        name: name.to_string(),
        message: e.emit_to_string_with_path(&source, name),
    })?;
    Ok(ValidatedShader {
        source,
        module,
        info,
    })
}
