//! The frame graph: each frame is a list of passes decided from the scene, each declaring
//! the resources it reads and writes. [`frame_passes`] is the one place that decides which
//! passes run and in what order, and [`validate`] checks that no pass reads what no earlier
//! pass (or the CPU upload) produced. The declarations describe the passes; the kernels'
//! bindings are checked separately, by name, when their bind groups are made.
//!
//! Today: triangle setup, the camera grid and primary rays, then per light its light-grid
//! fit, build, shadow-ray reorder and shadow trace, then shading, which reads the shadow mask.
//! A new stage (the uniform grid and its bounces) is a new [`PassKind`], its entries here and
//! its recording arm in `Renderer::record_pass`; what a pass produces for the CPU is listed
//! once in the renderer's readback outputs.

/// What a pass does; per-light passes carry the light's index.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PassKind {
    /// Deformation and triangle setup.
    TriangleSetup,
    /// The camera grid build.
    CameraGridBuild,
    /// Primary rays through the camera grid.
    PrimaryTrace,
    /// Shadow rays of a light and its light grid's projection.
    LightGridFit(u32),
    /// The light grid build under the fitted projection.
    LightGridBuild(u32),
    /// Algorithm 1: shadow rays sorted by light tile, split into chunks.
    ShadowReorder(u32),
    /// Any-hit of the light's shadow rays through its grid.
    ShadowTrace(u32),
    /// Shading of the primary hits under the visible lights.
    Shading,
}

/// One pass of the frame and what it does with the frame's named resources.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pass {
    /// What the renderer records for it.
    pub kind: PassKind,
    /// The pass's name, as it appears in timings and statistics.
    pub name: String,
    /// Resources it reads.
    pub reads: Vec<String>,
    /// Resources it writes.
    pub writes: Vec<String>,
}

fn pass(kind: PassKind, name: String, reads: &[&str], writes: &[&str]) -> Pass {
    let owned = |names: &[&str]| names.iter().map(|s| s.to_string()).collect();
    Pass {
        kind,
        name,
        reads: owned(reads),
        writes: owned(writes),
    }
}

/// Resources uploaded from the CPU before the first pass.
pub const FRAME_INPUTS: &[&str] = &[
    "rest vertices",
    "morph deltas",
    "triangles",
    "materials",
    "textures",
    "palette",
    "morph weights",
    "camera",
    "lights",
];

/// The passes of a frame with `lights` lights, in execution order.
pub fn frame_passes(lights: u32) -> Vec<Pass> {
    let mut passes = vec![
        pass(
            PassKind::TriangleSetup,
            "triangle setup".into(),
            &[
                "rest vertices",
                "morph deltas",
                "triangles",
                "materials",
                "palette",
                "morph weights",
            ],
            &[
                "world vertices",
                "world normals",
                "triangle vertices",
                "triangle flags",
                "triangle bounds",
                "triangle count",
                "scene bounds",
            ],
        ),
        pass(
            PassKind::CameraGridBuild,
            "camera grid build".into(),
            &[
                "camera",
                "triangle vertices",
                "triangle flags",
                "triangle count",
            ],
            &["camera grid"],
        ),
        pass(
            PassKind::PrimaryTrace,
            "primary trace".into(),
            &[
                "camera",
                "camera grid",
                "triangle vertices",
                "triangle flags",
            ],
            &["primary hits", "triangles tested"],
        ),
    ];
    for light in 0..lights {
        let rays = format!("shadow rays {light}");
        let grid = format!("light grid {light}");
        let chunks = format!("shadow chunks {light}");
        let named =
            |names: &[&str]| -> Vec<String> { names.iter().map(|s| s.to_string()).collect() };
        passes.push(Pass {
            kind: PassKind::LightGridFit(light),
            name: format!("light grid fit {light}"),
            reads: named(&["camera", "lights", "primary hits", "triangle vertices"]),
            writes: vec![rays.clone(), "shadow mask".into()],
        });
        passes.push(Pass {
            kind: PassKind::LightGridBuild(light),
            name: format!("light grid build {light}"),
            reads: [
                rays.as_str(),
                "triangle vertices",
                "triangle flags",
                "triangle count",
            ]
            .map(String::from)
            .to_vec(),
            writes: vec![grid.clone()],
        });
        passes.push(Pass {
            kind: PassKind::ShadowReorder(light),
            name: format!("shadow reorder {light}"),
            reads: vec![rays.clone(), grid.clone()],
            writes: vec![chunks.clone()],
        });
        passes.push(Pass {
            kind: PassKind::ShadowTrace(light),
            name: format!("shadow trace {light}"),
            reads: vec![
                rays,
                grid,
                chunks,
                "triangle vertices".into(),
                "triangle flags".into(),
                "shadow mask".into(),
            ],
            writes: vec!["shadow mask".into(), format!("light stats {light}")],
        });
    }
    let mut shading_reads = vec![
        "camera",
        "primary hits",
        "triangles",
        "rest vertices",
        "world normals",
        "triangle vertices",
        "materials",
        "textures",
        "lights",
    ];
    if lights > 0 {
        shading_reads.push("shadow mask");
    }
    passes.push(pass(
        PassKind::Shading,
        "shading".into(),
        &shading_reads,
        &["radiance", "image", "normal aov"],
    ));
    passes
}

/// Checks that every pass reads only frame inputs or what an earlier pass wrote, and that
/// names are unique; returns the first problem.
pub fn validate(inputs: &[&str], passes: &[Pass]) -> Result<(), String> {
    let mut available: Vec<&str> = inputs.to_vec();
    for (i, pass) in passes.iter().enumerate() {
        if passes[..i].iter().any(|p| p.name == pass.name) {
            return Err(format!("pass {:?} appears twice", pass.name));
        }
        if let Some(missing) = pass.reads.iter().find(|r| !available.contains(&r.as_str())) {
            return Err(format!(
                "pass {:?} reads {missing:?} before any pass writes it",
                pass.name
            ));
        }
        available.extend(pass.writes.iter().map(String::as_str));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_graph_is_well_ordered_for_any_light_count() {
        for lights in [0, 1, 2, 17] {
            let passes = frame_passes(lights);
            validate(FRAME_INPUTS, &passes).unwrap();
            assert_eq!(passes.len(), 4 + 4 * lights as usize);
        }
        let kinds: Vec<PassKind> = frame_passes(1).iter().map(|p| p.kind).collect();
        assert_eq!(
            kinds[3..],
            [
                PassKind::LightGridFit(0),
                PassKind::LightGridBuild(0),
                PassKind::ShadowReorder(0),
                PassKind::ShadowTrace(0),
                PassKind::Shading
            ]
        );
    }

    #[test]
    fn misordered_or_duplicated_passes_are_rejected() {
        let mut passes = frame_passes(2);
        passes.swap(0, 1);
        assert!(validate(FRAME_INPUTS, &passes)
            .unwrap_err()
            .contains("camera grid build"));
        let mut passes = frame_passes(1);
        passes.swap(4, 5);
        assert!(validate(FRAME_INPUTS, &passes)
            .unwrap_err()
            .contains("shadow reorder 0"));
        let passes = frame_passes(0);
        let twice = [passes[0].clone(), passes[0].clone()];
        assert!(validate(FRAME_INPUTS, &twice)
            .unwrap_err()
            .contains("twice"));
    }
}
