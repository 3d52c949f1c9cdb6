//! What the benches share: the scene folder, a plain OBJ reader, a procedural scene and the
//! report helpers (`report`: markdown tables, log-log slopes, dates) and the counting walks
//! of the reproduction bench (`walk`), the camera-grid benches' scenes and views (`views`).
#![allow(dead_code)]

pub mod report;
pub mod views;
pub mod walk;

use std::path::{Path, PathBuf};

use glam::Vec3;

/// The shared scenes: `GRIDRT_SCENES`, else `../shared/scenes` beside the checkout (which a
/// git worktree elsewhere lacks).
pub fn scenes_root() -> PathBuf {
    std::env::var_os("GRIDRT_SCENES")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/scenes"))
}

/// Positions of an OBJ file's faces (fan-triangulated; negative indices are relative), or
/// `None` when the file cannot be read or names a vertex it does not have.
pub fn load_obj(path: &Path) -> Option<Vec<[Vec3; 3]>> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for line in text.lines() {
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let c: Vec<f32> = words.take(3).filter_map(|w| w.parse().ok()).collect();
                positions.push(Vec3::new(*c.first()?, *c.get(1)?, *c.get(2)?));
            }
            Some("f") => {
                let corners: Vec<usize> = words
                    .filter_map(|w| w.split('/').next()?.parse::<i64>().ok())
                    .map(|i| {
                        if i < 0 {
                            (positions.len() as i64 + i) as usize
                        } else {
                            (i as usize).wrapping_sub(1)
                        }
                    })
                    .collect();
                for k in 1..corners.len().saturating_sub(1) {
                    triangles.push([
                        *positions.get(corners[0])?,
                        *positions.get(corners[k])?,
                        *positions.get(corners[k + 1])?,
                    ]);
                }
            }
            _ => {}
        }
    }
    Some(triangles)
}

/// 8 x 8 spheres of 1280 triangles on a plane (82k triangles).
pub fn sphere_field() -> Vec<[Vec3; 3]> {
    let mut tris = Vec::new();
    for i in 0..8 {
        for j in 0..8 {
            let centre = Vec3::new(i as f32 - 3.5, 0.0, j as f32 - 3.5) * 1.2;
            tris.extend(gridrt::internals::reference::shapes::icosphere(
                centre, 0.5, 3,
            ));
        }
    }
    tris
}
