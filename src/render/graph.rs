//! The frame graph: each frame is a list of named passes, each declaring the resources it
//! reads and writes. [`FRAME_PASSES`] is the one place that decides their order, and
//! [`validate`] checks that no pass reads what no earlier pass (or the CPU upload) produced.
//! The declarations describe the passes; the kernels' bindings are checked separately, by
//! name, when their bind groups are made. Adding a stage (the light grids and shadow rays,
//! the uniform grid and secondary rays) means adding its entry here and its recording arm in
//! `Renderer::record_pass`.

/// What one pass of the frame does with the frame's named resources.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PassInfo {
    /// The pass's name, as it appears in timings and statistics.
    pub name: &'static str,
    /// Resources it reads.
    pub reads: &'static [&'static str],
    /// Resources it writes.
    pub writes: &'static [&'static str],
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

/// The passes of a frame, in execution order.
pub const FRAME_PASSES: &[PassInfo] = &[
    PassInfo {
        name: "triangle setup",
        reads: &[
            "rest vertices",
            "morph deltas",
            "triangles",
            "materials",
            "palette",
            "morph weights",
        ],
        writes: &[
            "world vertices",
            "world normals",
            "triangle vertices",
            "triangle flags",
            "triangle bounds",
            "triangle count",
            "scene bounds",
        ],
    },
    PassInfo {
        name: "camera grid build",
        reads: &[
            "camera",
            "triangle vertices",
            "triangle flags",
            "triangle count",
        ],
        writes: &["camera grid"],
    },
    PassInfo {
        name: "primary trace",
        reads: &[
            "camera",
            "camera grid",
            "triangle vertices",
            "triangle flags",
        ],
        writes: &["primary hits", "triangles tested"],
    },
    PassInfo {
        name: "shading",
        reads: &[
            "camera",
            "primary hits",
            "triangles",
            "rest vertices",
            "world normals",
            "triangle vertices",
            "materials",
            "textures",
            "lights",
        ],
        writes: &["radiance", "image", "normal aov"],
    },
];

/// Checks that every pass reads only frame inputs or what an earlier pass wrote, and that
/// names are unique; returns the first problem.
pub fn validate(inputs: &[&str], passes: &[PassInfo]) -> Result<(), String> {
    let mut available: Vec<&str> = inputs.to_vec();
    for (i, pass) in passes.iter().enumerate() {
        if passes[..i].iter().any(|p| p.name == pass.name) {
            return Err(format!("pass {:?} appears twice", pass.name));
        }
        if let Some(missing) = pass.reads.iter().find(|r| !available.contains(r)) {
            return Err(format!(
                "pass {:?} reads {missing:?} before any pass writes it",
                pass.name
            ));
        }
        available.extend_from_slice(pass.writes);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_graph_is_well_ordered() {
        validate(FRAME_INPUTS, FRAME_PASSES).unwrap();
    }

    #[test]
    fn misordered_or_duplicated_passes_are_rejected() {
        let mut passes = FRAME_PASSES.to_vec();
        passes.swap(0, 1);
        assert!(validate(FRAME_INPUTS, &passes)
            .unwrap_err()
            .contains("camera grid build"));
        let twice = [FRAME_PASSES[0], FRAME_PASSES[0]];
        assert!(validate(FRAME_INPUTS, &twice)
            .unwrap_err()
            .contains("twice"));
    }
}
