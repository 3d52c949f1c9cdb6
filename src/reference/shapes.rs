//! Closed test shapes with known properties, shared by tests and benchmarks.

use glam::Vec3;

/// An icosphere of `20 * 4^subdivisions` triangles and `radius` around `centre`,
/// watertight (neighbours share midpoints exactly) and counter-clockwise seen from outside.
pub fn icosphere(centre: Vec3, radius: f32, subdivisions: u32) -> Vec<[Vec3; 3]> {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let v = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .map(|(x, y, z)| Vec3::new(x, y, z).normalize());
    let faces = [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    let mut tris: Vec<[Vec3; 3]> = faces.iter().map(|f| f.map(|i| v[i])).collect();
    for _ in 0..subdivisions {
        tris = tris
            .iter()
            .flat_map(|&[a, b, c]| {
                // a + b == b + a exactly, so neighbours share midpoints: watertight.
                let (ab, bc, ca) = (
                    (a + b).normalize(),
                    (b + c).normalize(),
                    (c + a).normalize(),
                );
                [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
            })
            .collect();
    }
    tris.into_iter()
        .map(|[a, b, c]| {
            let outward = (b - a).cross(c - a).dot(a + b + c) > 0.0;
            let tri = if outward { [a, b, c] } else { [a, c, b] };
            tri.map(|p| centre + p * radius)
        })
        .collect()
}

/// A torus around `centre` in the xy plane (major radius `major`, tube radius `minor`) of
/// `2 * rings * sides` triangles, watertight (every vertex computed once and shared) and
/// counter-clockwise seen from outside.
pub fn torus(centre: Vec3, major: f32, minor: f32, rings: u32, sides: u32) -> Vec<[Vec3; 3]> {
    use std::f32::consts::TAU;
    let vertex = |i: u32, j: u32| {
        let (u, v) = (
            TAU * (i % rings) as f32 / rings as f32,
            TAU * (j % sides) as f32 / sides as f32,
        );
        let r = major + minor * v.cos();
        centre + Vec3::new(r * u.cos(), r * u.sin(), minor * v.sin())
    };
    let grid: Vec<Vec<Vec3>> = (0..rings)
        .map(|i| (0..sides).map(|j| vertex(i, j)).collect())
        .collect();
    let at = |i: u32, j: u32| grid[(i % rings) as usize][(j % sides) as usize];
    let mut tris = Vec::with_capacity(2 * (rings * sides) as usize);
    for i in 0..rings {
        for j in 0..sides {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
    }
    tris
}

/// The axis-aligned cube `centre ± half` with every face split into `n x n` squares of two
/// triangles (`12 n²` triangles), watertight (corners come from integer lattice points, so
/// faces that share an edge share its vertices exactly) and counter-clockwise from outside.
pub fn subdivided_cube(centre: Vec3, half: f32, n: u32) -> Vec<[Vec3; 3]> {
    let coordinate = |i: u32| half * (2.0 * i as f32 / n as f32 - 1.0);
    let point =
        |p: [u32; 3]| centre + Vec3::new(coordinate(p[0]), coordinate(p[1]), coordinate(p[2]));
    let mut tris = Vec::with_capacity(12 * (n * n) as usize);
    for axis in 0..3 {
        let (a1, a2) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0, n] {
            for i in 0..n {
                for j in 0..n {
                    let corner = |di: u32, dj: u32| {
                        let mut p = [0; 3];
                        p[axis] = side;
                        p[a1] = i + di;
                        p[a2] = j + dj;
                        point(p)
                    };
                    let (p00, p10, p11, p01) =
                        (corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1));
                    // (a1, a2, axis) is right-handed: counter-clockwise in (a1, a2) faces +axis.
                    if side == n {
                        tris.push([p00, p10, p11]);
                        tris.push([p00, p11, p01]);
                    } else {
                        tris.push([p00, p11, p10]);
                        tris.push([p00, p01, p11]);
                    }
                }
            }
        }
    }
    tris
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// Every edge of a closed, consistently wound mesh appears once in each direction.
    fn assert_closed_and_outward(tris: &[[Vec3; 3]], centre: Vec3, convex: bool) {
        let key = |p: Vec3| p.to_array().map(f32::to_bits);
        let mut edges: HashMap<([u32; 3], [u32; 3]), i32> = HashMap::new();
        for t in tris {
            for k in 0..3 {
                *edges.entry((key(t[k]), key(t[(k + 1) % 3]))).or_default() += 1;
            }
            if convex {
                let n = (t[1] - t[0]).cross(t[2] - t[0]);
                assert!(
                    n.dot(t[0] + t[1] + t[2] - 3.0 * centre) > 0.0,
                    "inward face {t:?}"
                );
            }
        }
        for (&(a, b), &count) in &edges {
            assert_eq!(count, 1, "edge used {count} times in one direction");
            assert_eq!(edges.get(&(b, a)), Some(&1), "edge without its twin");
        }
    }

    #[test]
    fn shapes_are_closed_and_wound_outward() {
        let c = Vec3::new(1.0, -2.0, 3.0);
        assert_closed_and_outward(&icosphere(c, 2.0, 2), c, true);
        assert_closed_and_outward(&subdivided_cube(c, 1.5, 4), c, true);
        let torus = torus(c, 2.0, 0.5, 12, 8);
        assert_eq!(torus.len(), 192);
        assert_closed_and_outward(&torus, c, false);
        // Outward on the outer equator: the normal points away from the axis.
        let t = torus[0];
        let n = (t[1] - t[0]).cross(t[2] - t[0]);
        let mid = (t[0] + t[1] + t[2]) / 3.0 - c;
        assert!(n.dot(Vec3::new(mid.x, mid.y, 0.0)) > 0.0);
    }
}
