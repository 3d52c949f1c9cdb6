//! Every shader composes and validates with naga, every GPU struct declared in Rust has
//! the same layout as its WGSL twin, and the constants Rust mirrors have the same values. Needs
//! no GPU.

use gridrt::internals::camera_grid::{DispatchArgs, GpuBruteForce};
use gridrt::internals::shadow::light_grid_fit;
use gridrt::internals::{kernel, layout, shader};

#[path = "common/uniform_branches.rs"]
mod uniform_branches;

#[test]
fn every_stage_shader_validates_with_naga() {
    let names: Vec<&str> = shader::stage_shaders().collect();
    assert!(names.len() >= 3, "found shaders: {names:?}");
    for name in names {
        if let Err(e) = shader::validate(name) {
            panic!("{e}");
        }
    }
}

#[test]
fn every_entry_point_reflects_a_group_zero_layout() {
    for name in shader::stage_shaders() {
        let validated = shader::validate(name).unwrap();
        for entry in &validated.module.entry_points {
            let (slots, size) =
                kernel::reflect(&validated, name, &entry.name).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                size.iter().product::<u32>() <= 256,
                "{name}:{} workgroup {size:?}",
                entry.name
            );
            let mut bindings: Vec<u32> = slots.iter().map(|s| s.binding).collect();
            bindings.dedup();
            assert_eq!(
                bindings.len(),
                slots.len(),
                "{name}:{} binding reused",
                entry.name
            );
        }
    }
}

/// Members and offsets of a WGSL struct named `name`, if the module declares one.
/// WGPU's GL backend allows 16 storage buffers per shader stage.
const GL_STORAGE_BUFFERS_PER_STAGE: usize = 16;

#[test]
fn every_entry_point_fits_gl_storage_buffers_and_reads_windowed_buffers_through_both_windows() {
    for name in shader::stage_shaders() {
        let validated = shader::validate(name).unwrap();
        for entry in &validated.module.entry_points {
            let (slots, _) = kernel::reflect(&validated, name, &entry.name).unwrap();
            let storage = slots
                .iter()
                .filter(|s| s.kind != kernel::BindingKind::Uniform)
                .count();
            assert!(
                storage <= GL_STORAGE_BUFFERS_PER_STAGE,
                "{name}:{} binds {storage} storage buffers",
                entry.name
            );
            // A kernel reading a windowed buffer raw would miss the elements of its second
            // window once a scene outgrows one binding.
            let uses = |binding: &str| slots.iter().any(|s| s.name == binding);
            for windowed in &kernel::WINDOWED {
                assert_eq!(
                    uses(windowed.first),
                    uses(windowed.second),
                    "{name}:{} must use {} and {} together (through their accessor)",
                    entry.name,
                    windowed.first,
                    windowed.second
                );
            }
        }
    }
}

fn wgsl_struct(module: &naga::Module, name: &str) -> Option<(Vec<(String, usize)>, usize)> {
    module.types.iter().find_map(|(_, ty)| match &ty.inner {
        naga::TypeInner::Struct { members, span } if ty.name.as_deref() == Some(name) => Some((
            members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
                .collect(),
            *span as usize,
        )),
        _ => None,
    })
}

#[test]
fn gpu_structs_match_their_wgsl_declarations() {
    for rust in layout::all_gpu_structs() {
        let mut seen_in = Vec::new();
        for name in shader::stage_shaders() {
            let module = shader::validate(name).unwrap().module;
            if let Some((members, span)) = wgsl_struct(&module, rust.name) {
                let rust_fields: Vec<(String, usize)> = rust
                    .fields
                    .iter()
                    .map(|(f, o)| (f.to_string(), *o))
                    .collect();
                assert_eq!(members, rust_fields, "{} in {name}: members", rust.name);
                assert_eq!(span, rust.size, "{} in {name}: size", rust.name);
                seen_in.push(name);
            }
        }
        assert!(
            !seen_in.is_empty(),
            "{} is declared in no shader",
            rust.name
        );
    }
}

#[test]
fn imports_are_resolved_once_and_bad_imports_are_errors() {
    let composed = shader::compose("radix_sort.wgsl").unwrap();
    assert_eq!(composed.matches("fn div_ceil").count(), 1);
    assert!(!composed.contains("#import"));
    assert!(shader::compose("no_such.wgsl").is_err());
}

#[test]
fn fold_dispatch_covers_every_workgroup() {
    use gridrt::internals::gpu::{fold_dispatch, MAX_WORKGROUPS_PER_DIMENSION as MAX};
    for n in [
        0,
        1,
        MAX - 1,
        MAX,
        MAX + 1,
        2 * MAX,
        2 * MAX + 1,
        1 << 24,
        MAX * MAX,
    ] {
        let [x, y, z] = fold_dispatch(n);
        assert!(x <= MAX && y <= MAX && z == 1, "{n}: {x}x{y}");
        let total = u64::from(x) * u64::from(y);
        assert!(total >= u64::from(n), "{n}: {x}x{y} too small");
        assert!(
            total - u64::from(n) < u64::from(y),
            "{n}: {x}x{y} wastes a whole row"
        );
    }
}

#[test]
fn subgroup_shaders_validate_only_with_the_subgroup_capability() {
    let names: Vec<&str> = shader::stage_shaders()
        .filter(|name| shader::uses_subgroups(name))
        .collect();
    assert!(names.contains(&"scan_subgroup.wgsl"), "found {names:?}");
    for name in names {
        shader::validate(name).unwrap_or_else(|e| panic!("{e}"));
        let source = shader::compose(name).unwrap();
        let module = naga::front::wgsl::parse_str(&source).unwrap();
        let without = naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::default(),
        )
        .validate(&module);
        assert!(
            without.is_err(),
            "{name} validates without subgroups: drop `_subgroup` from its name"
        );
    }
}

/// The value of the `const NAME: u32` of a module.
fn wgsl_u32_constant(module: &naga::Module, name: &str) -> Option<u32> {
    let (_, constant) = module
        .constants
        .iter()
        .find(|(_, c)| c.name.as_deref() == Some(name))?;
    match module.global_expressions[constant.init] {
        naga::Expression::Literal(naga::Literal::U32(value)) => Some(value),
        _ => None,
    }
}

#[test]
fn rust_mirrors_of_shader_constants_agree() {
    let work_items = shader::validate("camera_grid_work_items.wgsl")
        .unwrap()
        .module;
    for (i, args) in DispatchArgs::ALL.into_iter().enumerate() {
        assert_eq!(
            args as usize, i,
            "{args:?} out of order in DispatchArgs::ALL"
        );
    }
    for (_, constant) in work_items.constants.iter() {
        let name = constant.name.as_deref().unwrap_or_default();
        assert!(
            !name.starts_with("DISPATCH_")
                || DispatchArgs::ALL.iter().any(|a| a.wgsl_name() == name),
            "{name} has no DispatchArgs variant"
        );
    }
    for args in DispatchArgs::ALL {
        assert_eq!(
            wgsl_u32_constant(&work_items, args.wgsl_name()),
            Some(args.word()),
            "{args:?}"
        );
    }
    let brute_force = shader::validate("brute_force_trace.wgsl").unwrap().module;
    assert_eq!(
        wgsl_u32_constant(&brute_force, "BATCH"),
        Some(GpuBruteForce::GROUP_SIZE)
    );
    assert_eq!(
        wgsl_u32_constant(&brute_force, "RAYS_PER_INVOCATION"),
        Some(GpuBruteForce::DIRECT_RAYS_PER_INVOCATION)
    );
    let fit = shader::validate("light_grid_fit.wgsl").unwrap().module;
    for (name, value) in [
        ("GROUP_SIZE", light_grid_fit::GROUP_SIZE),
        ("ITEMS", light_grid_fit::ITEMS),
        ("TILE_RAYS_DISPATCH", light_grid_fit::TILE_RAYS_DISPATCH),
    ] {
        assert_eq!(wgsl_u32_constant(&fit, name), Some(value), "{name}");
    }
}

/// Large kernels lavapipe was measured compiling again at every dispatch because they
/// branched on uniform values alone (`tests/common/uniform_branches.rs`; BENCHMARKS.md,
/// "Kernels lavapipe compiled at every dispatch"), and the tracers whose branches were on
/// uniforms that change from dispatch to dispatch (EC's mode, the LBVH's round). The other
/// kernels the finder reports were measured not to be compiled again (lavapipe drops the
/// inlining after the first dispatch when it does not halve the kernel).
const HELD_TO_NO_UNIFORM_BRANCHES: &[(&str, &str)] = &[
    ("camera_grid_bin.wgsl", "bin_triangles"),
    ("light_grid_fit.wgsl", "generate_rays"),
    ("light_grid_fit.wgsl", "generate_tile_rays"),
    ("light_grid_fit.wgsl", "fit_frame"),
    ("shade.wgsl", "shade"),
    ("shade.wgsl", "shade_tiles"),
    ("primary_rays.wgsl", "generate_primary_rays"),
    ("brute_force_trace.wgsl", "trace_all"),
    ("brute_force_trace.wgsl", "trace_all_direct"),
    ("ivw_trace.wgsl", "walk"),
    ("ec_trace.wgsl", "trace_items"),
    ("lbvh_traverse.wgsl", "closest_hit"),
    ("lbvh_traverse.wgsl", "any_hit"),
    ("bounce_shade.wgsl", "shade_rays"),
    ("bounce_shadow_rays.wgsl", "spawn_shadow_rays"),
];

#[test]
fn large_frame_kernels_do_not_branch_on_uniform_values_alone() {
    let mut found = Vec::new();
    for &(name, entry) in HELD_TO_NO_UNIFORM_BRANCHES {
        let validated = shader::validate(name).unwrap();
        for branch in uniform_branches::find(&validated.module, &validated.source, entry) {
            found.push(format!(
                "{name}:{entry} in {} (line {} of the composed source): {}",
                branch.function, branch.line, branch.text
            ));
        }
    }
    assert!(
        found.is_empty(),
        "branches on uniform values alone (select instead, or use an override):\n{}",
        found.join("\n")
    );
}

#[test]
fn the_uniform_branch_finder_reports_exactly_the_uniform_branches() {
    let source = "\
struct P { n: u32, k: u32 }
@group(0) @binding(0) var<uniform> p: P;
@group(0) @binding(1) var<storage, read_write> out: array<u32>;
override CASE: u32 = 0u;
fn twice(x: u32) -> u32 { return x * 2u; }
fn store_if_above(x: u32, limit: u32) { if x > limit { out[7] = x; } }
@compute @workgroup_size(1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if p.n > 3u { out[0] = 1u; }
    if id.x > p.n { out[1] = 1u; }
    if CASE == 1u { out[2] = 1u; }
    for (var i = 0u; i < p.k; i++) { out[i] = 0u; }
    for (var i = 0u; i < out[5]; i++) { out[i] = 0u; }
    if twice(p.k) == 2u { out[3] = 1u; }
    if p.n > 0u && id.x > 1u { out[4] = 1u; }
    out[6] = select(0u, 1u, (p.n > 3u) & (id.x > 1u));
    var n = p.n;
    for (var i = 0u; i < n; i++) { out[i] = 2u; }
    for (var i = 0u; i < 4u; i++) { if i >= p.k { break; } out[i] = 3u; }
    var m = id.x;
    for (var i = 0u; i < m; i++) { out[i] = 4u; }
    store_if_above(p.n, 2u);
    store_if_above(id.x, p.k);
}
";
    let module = naga::front::wgsl::parse_str(source).unwrap();
    let found = uniform_branches::find(&module, source, "main");
    let lines: Vec<(u32, &str)> = found
        .iter()
        .map(|b| (b.line, b.function.as_str()))
        .collect();
    assert_eq!(
        lines,
        [
            (6, "store_if_above"),
            (9, "main"),
            (12, "main"),
            (14, "main"),
            (15, "main"),
            (18, "main"),
            (19, "main")
        ],
        "{found:#?}"
    );
}
