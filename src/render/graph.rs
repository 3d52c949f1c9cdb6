//! The frame graph: each frame is a list of passes decided from the scene, each declaring
//! the resources it reads and writes. [`frame_passes`] is the one place that decides which
//! passes run and in what order, and [`validate`] checks that no pass reads what no earlier
//! pass (or the CPU upload) produced. The declarations describe the passes; the kernels'
//! bindings are checked separately, by name, when their bind groups are made.
//!
//! Today: triangle setup, the camera grid and primary rays, then per light its light-grid
//! fit, build, shadow-ray reorder and shadow trace, then shading, which reads the shadow mask.
//! With another [`Accel`], the uniform grid or the LBVH is built instead of the camera grid,
//! and each light's shadow rays are traced through it instead of a light grid.
//! A new stage (the uniform grid and its bounces) is a new [`PassKind`], its entries here and
//! its recording arm in `Renderer::record_pass`; what a pass produces for the CPU is listed
//! once in the renderer's readback outputs.

use super::Accel;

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
    /// The per-frame LBVH build.
    LbvhBuild,
    /// Primary rays through the uniform grid (IVW).
    UniformPrimaryTrace,
    /// Primary rays through the LBVH.
    LbvhPrimaryTrace,
    /// A light's shadow rays alone, for tracers other than its light grid.
    ShadowRays(u32),
    /// Any-hit of the light's shadow rays through the uniform grid (IVW).
    UniformShadowTrace(u32),
    /// Any-hit of the light's shadow rays through the LBVH.
    LbvhShadowTrace(u32),
    /// Shading of the primary hits under the visible lights.
    Shading,
    /// The per-frame uniform grid over the frame's triangles (secondary rays and
    /// `Accel::Uniform`).
    UniformGridBuild,
    /// The secondary rays of a bounce (1-based): children of the previous bounce's hits.
    BounceSpawn(u32),
    /// The bounces' outputs (first-ray AOV, counters) of a frame whose scene spawns no
    /// secondary ray ([`FrameShape::opaque`]), which traces none.
    NoBounces,
    /// Closest hits of a bounce's rays through the uniform grid.
    BounceTrace(u32),
    /// Shadow rays of a bounce's hits, any-hit through the uniform grid.
    BounceShadows(u32),
    /// Shading of a bounce's hits, summed into their pixels (the image after the last).
    BounceShade(u32),
}

/// What decides a frame's passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameShape {
    /// Lights of the frame (each gets its shadow passes).
    pub lights: u32,
    /// Bounces of secondary rays (0: none).
    pub bounces: u32,
    /// What primary and shadow rays are traced through.
    pub accel: Accel,
    /// No material of the scene mirrors or transmits, at any time: no hit spawns a secondary
    /// ray, so the bounces are left out (and the uniform grid with them, unless `accel`
    /// traces through it); their outputs are those of bounces without rays.
    pub opaque: bool,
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

/// The passes of a frame of `shape`, in execution order.
pub fn frame_passes(shape: &FrameShape) -> Vec<Pass> {
    let lights = shape.lights;
    let mut passes = vec![pass(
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
    )];
    let traces_bounces = shape.bounces > 0 && !shape.opaque;
    if traces_bounces || shape.accel == Accel::Uniform {
        passes.push(pass(
            PassKind::UniformGridBuild,
            "uniform grid build".into(),
            &[
                "triangle vertices",
                "triangle flags",
                "triangle count",
                "scene bounds",
            ],
            &["uniform grid"],
        ));
    }
    let primary = ["camera", "triangle vertices", "triangle flags"];
    let primary_writes = ["primary hits", "triangles tested"];
    match shape.accel {
        Accel::Grids => passes.extend(camera_grid_passes()),
        Accel::Uniform => passes.push(pass(
            PassKind::UniformPrimaryTrace,
            "primary trace".into(),
            &[&primary[..], &["uniform grid"]].concat(),
            &primary_writes[..1],
        )),
        Accel::Bvh => {
            passes.push(pass(
                PassKind::LbvhBuild,
                "lbvh build".into(),
                &["triangle vertices", "triangle flags", "triangle count"],
                &["lbvh"],
            ));
            passes.push(pass(
                PassKind::LbvhPrimaryTrace,
                "primary trace".into(),
                &[&primary[..], &["lbvh"]].concat(),
                &primary_writes[..1],
            ));
        }
    }
    for light in 0..lights {
        match shape.accel {
            Accel::Grids => passes.extend(light_grid_passes(light)),
            Accel::Uniform => passes.extend(object_space_shadow_passes(
                light,
                PassKind::UniformShadowTrace(light),
                "uniform grid",
            )),
            Accel::Bvh => passes.extend(object_space_shadow_passes(
                light,
                PassKind::LbvhShadowTrace(light),
                "lbvh",
            )),
        }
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
    if traces_bounces {
        passes.extend(bounce_passes(shape));
    } else if shape.bounces > 0 {
        // The image is the shading's: with no mirror or transmission, a hit that would
        // spawn keeps all of its local term, as one that does not.
        passes.push(pass(
            PassKind::NoBounces,
            "no bounces".into(),
            &[],
            &["bounce1 aov"],
        ));
    }
    passes
}

/// The passes of the secondary rays, after the primary shading: per bounce its rays, their
/// closest hits, their shadow rays (with lights) and their shading into the radiance.
fn bounce_passes(shape: &FrameShape) -> Vec<Pass> {
    let mut passes = Vec::new();
    let surface = [
        "triangles",
        "rest vertices",
        "world normals",
        "triangle vertices",
        "materials",
        "textures",
    ];
    let named = |names: &[&str]| -> Vec<String> { names.iter().map(|s| s.to_string()).collect() };
    for bounce in 1..=shape.bounces {
        let parents = if bounce == 1 {
            "primary hits".to_string()
        } else {
            format!("bounce hits {}", bounce - 1)
        };
        let rays = format!("bounce rays {bounce}");
        let hits = format!("bounce hits {bounce}");
        let mut reads = named(&surface);
        reads.extend([parents, "camera".into()]);
        if bounce > 1 {
            reads.push(format!("bounce rays {}", bounce - 1));
        }
        passes.push(Pass {
            kind: PassKind::BounceSpawn(bounce),
            name: format!("bounce spawn {bounce}"),
            reads,
            writes: vec![rays.clone()],
        });
        passes.push(Pass {
            kind: PassKind::BounceTrace(bounce),
            name: format!("bounce trace {bounce}"),
            reads: vec![
                rays.clone(),
                "uniform grid".into(),
                "triangle vertices".into(),
                "triangle flags".into(),
            ],
            writes: vec![hits.clone()],
        });
        let mut shade_reads = named(&surface);
        shade_reads.extend([
            rays.clone(),
            hits.clone(),
            "lights".into(),
            "radiance".into(),
        ]);
        if shape.lights > 0 {
            let shadows = format!("bounce shadows {bounce}");
            let mut reads = named(&surface);
            reads.extend([
                rays,
                hits,
                "lights".into(),
                "uniform grid".into(),
                "triangle flags".into(),
            ]);
            passes.push(Pass {
                kind: PassKind::BounceShadows(bounce),
                name: format!("bounce shadows {bounce}"),
                reads,
                writes: vec![shadows.clone()],
            });
            shade_reads.push(shadows);
        }
        let mut writes = vec!["radiance".to_string()];
        if bounce == 1 {
            writes.push("bounce1 aov".into());
        }
        if bounce == shape.bounces {
            writes.push("image".into());
        }
        passes.push(Pass {
            kind: PassKind::BounceShade(bounce),
            name: format!("bounce shade {bounce}"),
            reads: shade_reads,
            writes,
        });
    }
    passes
}

/// A light's shadow rays and their any-hit `trace` through the frame's `structure`.
fn object_space_shadow_passes(light: u32, trace: PassKind, structure: &str) -> [Pass; 2] {
    let rays = format!("shadow rays {light}");
    [
        Pass {
            kind: PassKind::ShadowRays(light),
            name: rays.clone(),
            reads: ["camera", "lights", "primary hits", "triangle vertices"]
                .map(String::from)
                .to_vec(),
            writes: vec![rays.clone(), "shadow mask".into()],
        },
        Pass {
            kind: trace,
            name: format!("shadow trace {light}"),
            reads: [
                rays.as_str(),
                structure,
                "triangle vertices",
                "triangle flags",
                "shadow mask",
            ]
            .map(String::from)
            .to_vec(),
            writes: vec!["shadow mask".into(), format!("light stats {light}")],
        },
    ]
}

/// The camera grid's build and primary trace.
fn camera_grid_passes() -> [Pass; 2] {
    [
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
    ]
}

/// A light's light-grid fit, build, shadow reorder and shadow trace.
fn light_grid_passes(light: u32) -> [Pass; 4] {
    let rays = format!("shadow rays {light}");
    let grid = format!("light grid {light}");
    let chunks = format!("shadow chunks {light}");
    let named = |names: &[&str]| -> Vec<String> { names.iter().map(|s| s.to_string()).collect() };
    [
        Pass {
            kind: PassKind::LightGridFit(light),
            name: format!("light grid fit {light}"),
            reads: named(&["camera", "lights", "primary hits", "triangle vertices"]),
            writes: vec![rays.clone(), "shadow mask".into()],
        },
        Pass {
            kind: PassKind::LightGridBuild(light),
            name: format!("light grid build {light}"),
            reads: named(&[
                rays.as_str(),
                "triangle vertices",
                "triangle flags",
                "triangle count",
            ]),
            writes: vec![grid.clone()],
        },
        Pass {
            kind: PassKind::ShadowReorder(light),
            name: format!("shadow reorder {light}"),
            reads: vec![rays.clone(), grid.clone()],
            writes: vec![chunks.clone()],
        },
        Pass {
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
        },
    ]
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

    fn shape(lights: u32, accel: Accel) -> FrameShape {
        FrameShape {
            lights,
            accel,
            ..Default::default()
        }
    }

    fn kinds(shape: &FrameShape) -> Vec<PassKind> {
        frame_passes(shape).iter().map(|p| p.kind).collect()
    }

    #[test]
    fn the_frame_graph_is_well_ordered_for_any_light_count_and_accelerator() {
        for accel in [Accel::Grids, Accel::Uniform, Accel::Bvh] {
            // Passes before the lights, and per light.
            let (fixed, per_light) = match accel {
                Accel::Grids => (4, 4),
                Accel::Uniform | Accel::Bvh => (4, 2),
            };
            for lights in [0, 1, 2, 17] {
                let passes = frame_passes(&shape(lights, accel));
                validate(FRAME_INPUTS, &passes).unwrap();
                assert_eq!(passes.len(), fixed + per_light * lights as usize);
                // The stages keep their names whatever traces them.
                assert!(passes.iter().any(|p| p.name == "primary trace"));
                for light in 0..lights {
                    let name = format!("shadow trace {light}");
                    assert!(passes.iter().any(|p| p.name == name), "{accel:?}: {name}");
                }
            }
        }
        assert_eq!(
            kinds(&shape(1, Accel::Grids))[3..],
            [
                PassKind::LightGridFit(0),
                PassKind::LightGridBuild(0),
                PassKind::ShadowReorder(0),
                PassKind::ShadowTrace(0),
                PassKind::Shading
            ]
        );
        assert_eq!(
            kinds(&shape(2, Accel::Uniform)),
            [
                PassKind::TriangleSetup,
                PassKind::UniformGridBuild,
                PassKind::UniformPrimaryTrace,
                PassKind::ShadowRays(0),
                PassKind::UniformShadowTrace(0),
                PassKind::ShadowRays(1),
                PassKind::UniformShadowTrace(1),
                PassKind::Shading
            ]
        );
        assert_eq!(
            kinds(&shape(1, Accel::Bvh)),
            [
                PassKind::TriangleSetup,
                PassKind::LbvhBuild,
                PassKind::LbvhPrimaryTrace,
                PassKind::ShadowRays(0),
                PassKind::LbvhShadowTrace(0),
                PassKind::Shading
            ]
        );
        // Only the grids' frame builds grids in image or light space.
        for accel in [Accel::Uniform, Accel::Bvh] {
            assert!(!kinds(&shape(3, accel)).iter().any(|k| matches!(
                k,
                PassKind::CameraGridBuild
                    | PassKind::PrimaryTrace
                    | PassKind::LightGridFit(_)
                    | PassKind::LightGridBuild(_)
                    | PassKind::ShadowReorder(_)
                    | PassKind::ShadowTrace(_)
            )));
        }
    }

    #[test]
    fn bounces_add_the_uniform_grid_and_four_passes_each() {
        for (lights, bounces) in [(0, 1), (1, 1), (2, 3), (1, 8)] {
            let shape = FrameShape {
                lights,
                bounces,
                ..Default::default()
            };
            let passes = frame_passes(&shape);
            validate(FRAME_INPUTS, &passes).unwrap();
            let per_bounce = 3 + u32::from(lights > 0);
            assert_eq!(
                passes.len() as u32,
                5 + 4 * lights + per_bounce * bounces,
                "{shape:?}"
            );
            assert_eq!(passes[1].kind, PassKind::UniformGridBuild);
            assert_eq!(passes.last().unwrap().kind, PassKind::BounceShade(bounces));
        }
    }

    #[test]
    fn an_opaque_scene_traces_no_bounces_and_builds_the_uniform_grid_only_to_trace_through_it() {
        for accel in [Accel::Grids, Accel::Uniform, Accel::Bvh] {
            let opaque = FrameShape {
                lights: 2,
                bounces: 3,
                accel,
                opaque: true,
            };
            let passes = kinds(&opaque);
            validate(FRAME_INPUTS, &frame_passes(&opaque)).unwrap();
            let plain = kinds(&FrameShape {
                bounces: 0,
                ..opaque
            });
            assert_eq!(passes[..passes.len() - 1], plain[..], "{accel:?}");
            assert_eq!(passes.last(), Some(&PassKind::NoBounces));
            assert_eq!(
                passes.contains(&PassKind::UniformGridBuild),
                accel == Accel::Uniform
            );
        }
        let still = FrameShape {
            lights: 1,
            opaque: true,
            ..Default::default()
        };
        assert!(!kinds(&still).contains(&PassKind::NoBounces));
    }

    #[test]
    fn misordered_or_duplicated_passes_are_rejected() {
        let mut passes = frame_passes(&shape(2, Accel::Grids));
        passes.swap(0, 1);
        assert!(validate(FRAME_INPUTS, &passes)
            .unwrap_err()
            .contains("camera grid build"));
        let mut passes = frame_passes(&shape(1, Accel::Grids));
        passes.swap(4, 5);
        assert!(validate(FRAME_INPUTS, &passes)
            .unwrap_err()
            .contains("shadow reorder 0"));
        let passes = frame_passes(&shape(0, Accel::Grids));
        let twice = [passes[0].clone(), passes[0].clone()];
        assert!(validate(FRAME_INPUTS, &twice)
            .unwrap_err()
            .contains("twice"));
        // The object-space traces need their structure built first.
        for accel in [Accel::Uniform, Accel::Bvh] {
            let mut passes = frame_passes(&shape(1, accel));
            passes.swap(1, 2);
            assert!(validate(FRAME_INPUTS, &passes)
                .unwrap_err()
                .contains("primary trace"));
            let mut passes = frame_passes(&shape(1, accel));
            passes.swap(3, 4);
            assert!(validate(FRAME_INPUTS, &passes)
                .unwrap_err()
                .contains("shadow trace 0"));
        }
    }
}
