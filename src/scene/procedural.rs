//! Procedural shapes (plane, box, UV sphere) and a checker texture, shared by the built-in
//! scene and TOML scene files. Triangles wind counter-clockwise seen from outside.

use std::f32::consts::PI;

use glam::Vec3;

use crate::scene::material::Texture;

/// An indexed triangle mesh with normals and texture coordinates.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Shape {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    pub uvs: Vec<[f32; 2]>,
    pub triangles: Vec<[u32; 3]>,
}

/// A plane in y = 0 centred on the origin, `size = [x extent, z extent]`, facing +y, cut into
/// `subdivisions`² quads (two triangles each).
pub(crate) fn plane(size: [f32; 2], subdivisions: u32) -> Shape {
    let cells = subdivisions.max(1);
    let mut shape = Shape::default();
    for j in 0..=cells {
        for i in 0..=cells {
            let (u, v) = (i as f32 / cells as f32, j as f32 / cells as f32);
            shape
                .positions
                .push([(u - 0.5) * size[0], 0.0, (v - 0.5) * size[1]]);
            shape.normals.push([0.0, 1.0, 0.0]);
            shape.uvs.push([u, v]);
        }
    }
    let row = cells + 1;
    for j in 0..cells {
        for i in 0..cells {
            let a = j * row + i;
            let (b, c, d) = (a + row, a + 1, a + row + 1);
            shape.triangles.push([a, b, c]);
            shape.triangles.push([c, b, d]);
        }
    }
    shape
}

/// An axis-aligned box centred on the origin with edge lengths `size`; each face has its
/// own four vertices so normals are flat.
pub(crate) fn cuboid(size: [f32; 3]) -> Shape {
    let half = Vec3::from(size) * 0.5;
    let mut shape = Shape::default();
    // (normal, u axis, v axis) with u × v = normal, so the winding faces outward.
    let faces = [
        (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
    ];
    for (normal, u, v) in faces {
        let base = shape.positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let corner = (normal + u * su + v * sv) * half;
            shape.positions.push(corner.to_array());
            shape.normals.push(normal.to_array());
            shape.uvs.push([(su + 1.0) * 0.5, (1.0 - sv) * 0.5]);
        }
        shape.triangles.push([base, base + 1, base + 2]);
        shape.triangles.push([base, base + 2, base + 3]);
    }
    shape
}

/// A UV sphere of `radius` centred on the origin with `segments` around the y axis and
/// `rings` from pole to pole; the pole caps use one triangle per segment, so no triangle is
/// degenerate. Triangle count: `segments · (2 · rings - 2)`.
pub(crate) fn uv_sphere(radius: f32, segments: u32, rings: u32) -> Shape {
    let (segments, rings) = (segments.max(3), rings.max(2));
    let mut shape = Shape::default();
    for r in 0..=rings {
        let theta = PI * r as f32 / rings as f32;
        for s in 0..=segments {
            let phi = 2.0 * PI * s as f32 / segments as f32;
            let normal = Vec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            shape.positions.push((normal * radius).to_array());
            shape.normals.push(normal.to_array());
            shape
                .uvs
                .push([s as f32 / segments as f32, r as f32 / rings as f32]);
        }
    }
    let row = segments + 1;
    for r in 0..rings {
        for s in 0..segments {
            let a = r * row + s;
            let (b, c, d) = (a + row, a + 1, a + row + 1);
            if r != 0 {
                shape.triangles.push([a, c, b]);
            }
            if r != rings - 1 {
                shape.triangles.push([c, d, b]);
            }
        }
    }
    shape
}

/// Area-weighted vertex normals of a mesh (used for morph-target normal deltas).
pub(crate) fn vertex_normals(positions: &[[f32; 3]], triangles: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut sums = vec![Vec3::ZERO; positions.len()];
    for triangle in triangles {
        let [a, b, c] = triangle.map(|i| Vec3::from(positions[i as usize]));
        let face = (b - a).cross(c - a);
        for &i in triangle {
            sums[i as usize] += face;
        }
    }
    sums.into_iter()
        .map(|n| n.normalize_or_zero().to_array())
        .collect()
}

/// A `cells` x `cells` checkerboard of two colours, `cell_pixels` pixels per cell.
pub(crate) fn checker_texture(
    cells: u32,
    cell_pixels: u32,
    dark: [u8; 3],
    light: [u8; 3],
) -> Texture {
    let side = cells * cell_pixels;
    let mut rgba8 = Vec::with_capacity((side * side * 4) as usize);
    for y in 0..side {
        for x in 0..side {
            let colour = if (x / cell_pixels + y / cell_pixels) % 2 == 0 {
                dark
            } else {
                light
            };
            rgba8.extend_from_slice(&[colour[0], colour[1], colour[2], 255]);
        }
    }
    Texture {
        path: None,
        width: side,
        height: side,
        rgba8,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle's winding normal points away from the shape's centre.
    fn faces_outward(shape: &Shape) -> bool {
        shape.triangles.iter().all(|t| {
            let [a, b, c] = t.map(|i| Vec3::from(shape.positions[i as usize]));
            (b - a).cross(c - a).dot((a + b + c) / 3.0) > 0.0
        })
    }

    #[test]
    fn sphere_has_documented_count_and_faces_outward() {
        let sphere = uv_sphere(2.0, 8, 4);
        assert_eq!(sphere.triangles.len(), 8 * (2 * 4 - 2));
        assert!(faces_outward(&sphere));
        let areas_positive = sphere.triangles.iter().all(|t| {
            let [a, b, c] = t.map(|i| Vec3::from(sphere.positions[i as usize]));
            (b - a).cross(c - a).length() > 1e-6
        });
        assert!(areas_positive);
    }

    #[test]
    fn box_faces_outward_and_plane_faces_up() {
        let cube = cuboid([1.0, 2.0, 3.0]);
        assert_eq!(cube.triangles.len(), 12);
        assert!(faces_outward(&cube));
        let flat = plane([2.0, 2.0], 3);
        assert_eq!(flat.triangles.len(), 18);
        assert!(flat.triangles.iter().all(|t| {
            let [a, b, c] = t.map(|i| Vec3::from(flat.positions[i as usize]));
            (b - a).cross(c - a).y > 0.0
        }));
    }

    #[test]
    fn checker_alternates() {
        let texture = checker_texture(2, 1, [0, 0, 0], [255, 255, 255]);
        assert_eq!((texture.width, texture.height), (2, 2));
        assert_eq!(&texture.rgba8[0..4], &[0, 0, 0, 255]);
        assert_eq!(&texture.rgba8[4..8], &[255, 255, 255, 255]);
    }
}
