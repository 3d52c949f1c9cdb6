//! Plain-Rust mirror of the uniform grid build: [`resolve`] (`uniform_grid_count.wgsl:
//! resolve`), [`bin_triangles`] (count, emit and the overlap test, sorted by cell as the
//! radix sort leaves them: ascending triangle ids within a cell). Operations follow the WGSL
//! order, so on a device without fused multiply-adds in the guarded products the cells agree
//! exactly; `log2`/`exp2` in [`resolve`] may differ by ulps between devices.

use glam::{UVec3, Vec3};

use super::{UniformGridInfo, UniformGridParams};

fn mul(a: f32, b: f32) -> f32 {
    a * b
}

fn dot3(a: Vec3, b: Vec3) -> f32 {
    a.x * b.x + a.y * b.y + a.z * b.z
}

fn cross3(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

/// The grid `resolve` derives from the scene bounds (min, max; `lo > hi` when empty).
pub fn resolve(bounds: (Vec3, Vec3), params: &UniformGridParams) -> UniformGridInfo {
    let (mut lo, mut hi) = bounds;
    if !(lo.cmple(hi).all()) {
        lo = Vec3::ZERO;
        hi = Vec3::ZERO;
    }
    let extent = hi - lo;
    let max_extent = extent.max_element();
    let magnitude = lo.abs().max(hi.abs()).max_element();
    let pad = (max_extent * (1.0 / 1024.0))
        .max(magnitude * (1.0 / 65536.0))
        .max(1e-20);
    let origin = lo - Vec3::splat(pad);
    let size = extent + Vec3::splat(2.0 * pad);
    let max_axis = params.max_axis_cells;
    let mut dims = UVec3::splat(params.fixed_resolution);
    if params.fixed_resolution == 0 {
        let mut active = [true; 3];
        let mut per_unit = 0.0f32;
        let log_size = [size.x.log2(), size.y.log2(), size.z.log2()];
        let log_target = (params.target_cells as f32).log2();
        for _ in 0..3 {
            let k = active.iter().filter(|&&a| a).count();
            if k == 0 {
                break;
            }
            let log_volume: f32 = (0..3)
                .map(|a| if active[a] { log_size[a] } else { 0.0 })
                .fold(0.0, |s, x| s + x);
            per_unit = ((log_target - log_volume) / k as f32).exp2();
            let narrow: Vec<bool> = (0..3)
                .map(|a| active[a] && size[a] * per_unit < 1.0)
                .collect();
            if !narrow.iter().any(|&n| n) {
                break;
            }
            for a in 0..3 {
                active[a] &= !narrow[a];
            }
        }
        for a in 0..3 {
            let wanted = (size[a] * per_unit).floor();
            dims[a] = if active[a] {
                wanted.min(max_axis as f32).max(1.0) as u32
            } else {
                1
            };
        }
    }
    dims = dims.max(UVec3::ONE).min(UVec3::splat(max_axis));
    for _ in 0..64 {
        if dims.x * dims.y * dims.z <= params.max_cells {
            break;
        }
        if dims.x >= dims.y && dims.x >= dims.z {
            dims.x = (dims.x / 2).max(1);
        } else if dims.y >= dims.z {
            dims.y = (dims.y / 2).max(1);
        } else {
            dims.z = (dims.z / 2).max(1);
        }
    }
    let cell_size = size / dims.as_vec3();
    UniformGridInfo {
        origin: origin.to_array(),
        cell_count: dims.x * dims.y * dims.z,
        cell_size: cell_size.to_array(),
        triangle_count: params.triangle_count,
        inv_cell_size: (Vec3::ONE / cell_size).to_array(),
        margin_abs: magnitude * (1.0 / 524288.0),
        dims: dims.to_array(),
        invalid_key: u32::MAX >> params.max_cells.leading_zeros(),
    }
}

fn margin(grid: &UniformGridInfo) -> Vec3 {
    Vec3::from(grid.cell_size) * (1.0 / 64.0) + Vec3::splat(grid.margin_abs)
}

fn cell_of(grid: &UniformGridInfo, p: Vec3) -> UVec3 {
    let f = ((p - Vec3::from(grid.origin)) * Vec3::from(grid.inv_cell_size)).floor();
    let top = (UVec3::from(grid.dims) - UVec3::ONE).as_vec3();
    // WGSL's max/min pick the number over NaN, as f32::max/min do.
    f.max(Vec3::ZERO).min(top).as_uvec3()
}

fn cell_min_corner(grid: &UniformGridInfo, cell: UVec3) -> Vec3 {
    let c = cell.as_vec3();
    let s = Vec3::from(grid.cell_size);
    Vec3::from(grid.origin) + Vec3::new(mul(c.x, s.x), mul(c.y, s.y), mul(c.z, s.z))
}

fn axis_separates(p0: f32, p1: f32, p2: f32, r: f32) -> bool {
    p0.min(p1).min(p2) > r || p0.max(p1).max(p2) < -r
}

/// Separating-axis triangle-box test (`triangle_overlaps_box` in the WGSL).
pub fn triangle_overlaps_box(a: Vec3, b: Vec3, c: Vec3, centre: Vec3, half: Vec3) -> bool {
    let v0 = a - centre;
    let v1 = b - centre;
    let v2 = c - centre;
    for k in 0..3 {
        if axis_separates(v0[k], v1[k], v2[k], half[k]) {
            return false;
        }
    }
    let edges = [v1 - v0, v2 - v1, v0 - v2];
    let n = cross3(edges[0], edges[1]);
    let plane_r = mul(half.x, n.x.abs()) + mul(half.y, n.y.abs()) + mul(half.z, n.z.abs());
    let plane_d = dot3(n, v0);
    if plane_d > plane_r || plane_d < -plane_r {
        return false;
    }
    for e in edges {
        let rx = mul(half.y, e.z.abs()) + mul(half.z, e.y.abs());
        let px = |v: Vec3| mul(e.y, v.z) - mul(e.z, v.y);
        if axis_separates(px(v0), px(v1), px(v2), rx) {
            return false;
        }
        let ry = mul(half.x, e.z.abs()) + mul(half.z, e.x.abs());
        let py = |v: Vec3| mul(e.z, v.x) - mul(e.x, v.z);
        if axis_separates(py(v0), py(v1), py(v2), ry) {
            return false;
        }
        let rz = mul(half.x, e.y.abs()) + mul(half.y, e.x.abs());
        let pz = |v: Vec3| mul(e.x, v.y) - mul(e.y, v.x);
        if axis_separates(pz(v0), pz(v1), pz(v2), rz) {
            return false;
        }
    }
    true
}

/// What the build bins: per cell the ids of the valid triangles overlapping its widened box
/// (ascending), plus the candidate count (cells of the widened bounding boxes).
pub fn bin_triangles(
    grid: &UniformGridInfo,
    corners: &[[Vec3; 3]],
    valid: &[bool],
) -> (Vec<Vec<u32>>, u64) {
    let mut cells = vec![Vec::new(); grid.cell_count as usize];
    let mut candidates = 0u64;
    let m = margin(grid);
    let size = Vec3::from(grid.cell_size);
    for (id, (&[a, b, c], &ok)) in corners.iter().zip(valid).enumerate() {
        if !ok {
            continue;
        }
        let c0 = cell_of(grid, a.min(b).min(c) - m);
        let c1 = cell_of(grid, a.max(b).max(c) + m);
        for z in c0.z..=c1.z {
            for y in c0.y..=c1.y {
                for x in c0.x..=c1.x {
                    candidates += 1;
                    let cell = UVec3::new(x, y, z);
                    let centre = cell_min_corner(grid, cell) + size * 0.5;
                    let half = size * 0.5 + m;
                    if triangle_overlaps_box(a, b, c, centre, half) {
                        let d = grid.dims;
                        cells[(x + d[0] * (y + d[1] * z)) as usize].push(id as u32);
                    }
                }
            }
        }
    }
    (cells, candidates)
}
