// The uniform grid's shared declarations (Rust twins in `src/uniform_grid/`): the grid the
// build resolves on the GPU, cell addressing, the conservative triangle-box overlap test and
// the one ray-triangle call every uniform-grid tracer makes.

#import "shared/exact_math.wgsl"
#import "shared/intersect.wgsl"

// Written by `uniform_grid_count.wgsl:resolve`, read by every later stage.
struct UniformGridInfo {
    // Min corner of the grid box (the scene box, padded).
    origin: vec3<f32>,
    cell_count: u32,
    cell_size: vec3<f32>,
    triangle_count: u32,
    inv_cell_size: vec3<f32>,
    // Absolute widening of every cell box when triangles are binned, so rounding in the
    // binning and in a ray's walk never loses a triangle at a cell boundary.
    margin_abs: f32,
    dims: vec3<u32>,
    // Sort key of a rejected (cell, triangle) candidate: above every cell index.
    invalid_key: u32,
}

const GROUP_SIZE: u32 = 256u;

fn linear_cell(grid: UniformGridInfo, cell: vec3<u32>) -> u32 {
    return cell.x + grid.dims.x * (cell.y + grid.dims.y * cell.z);
}

// How much a cell box is widened on each axis: 1/64 of a cell plus the absolute margin.
fn cell_margin(grid: UniformGridInfo) -> vec3<f32> {
    return mul3(grid.cell_size, 1.0 / 64.0) + vec3<f32>(grid.margin_abs);
}

// Cell coordinate of `p` along each axis, clamped to the grid.
// Min corner of cell coordinate `cell`.
fn cell_min_corner(grid: UniformGridInfo, cell: vec3<u32>) -> vec3<f32> {
    let c = vec3<f32>(cell);
    return grid.origin + vec3<f32>(mul(c.x, grid.cell_size.x), mul(c.y, grid.cell_size.y), mul(c.z, grid.cell_size.z));
}

fn cell_of(grid: UniformGridInfo, p: vec3<f32>) -> vec3<u32> {
    let f = floor((p - grid.origin) * grid.inv_cell_size);
    let top = vec3<f32>(grid.dims - vec3<u32>(1u));
    // max/min also turn NaN into a valid cell.
    return vec3<u32>(min(max(f, vec3<f32>(0.0)), top));
}

// Separating-axis test (Akenine-Moeller) of a triangle against the box centre +- half: the
// 3 box axes, the triangle's normal and the 9 edge-cross axes. Conservative only up to
// rounding, which the callers' margin covers. Mirrors `cpu::triangle_overlaps_box`.
fn axis_separates(p0: f32, p1: f32, p2: f32, r: f32) -> bool {
    return min(min(p0, p1), p2) > r || max(max(p0, p1), p2) < -r;
}

fn triangle_overlaps_box(a: vec3<f32>, b: vec3<f32>, c: vec3<f32>, centre: vec3<f32>, half: vec3<f32>) -> bool {
    let v0 = a - centre;
    let v1 = b - centre;
    let v2 = c - centre;
    for (var k = 0u; k < 3u; k++) {
        if axis_separates(v0[k], v1[k], v2[k], half[k]) {
            return false;
        }
    }
    let edges = array<vec3<f32>, 3>(v1 - v0, v2 - v1, v0 - v2);
    let n = cross3(edges[0], edges[1]);
    let plane_r = mul(half.x, abs(n.x)) + mul(half.y, abs(n.y)) + mul(half.z, abs(n.z));
    let plane_d = dot3(n, v0);
    if plane_d > plane_r || plane_d < -plane_r {
        return false;
    }
    for (var j = 0u; j < 3u; j++) {
        let e = edges[j];
        // x cross e = (0, -e.z, e.y)
        let rx = mul(half.y, abs(e.z)) + mul(half.z, abs(e.y));
        if axis_separates(mul(e.y, v0.z) - mul(e.z, v0.y), mul(e.y, v1.z) - mul(e.z, v1.y), mul(e.y, v2.z) - mul(e.z, v2.y), rx) {
            return false;
        }
        // y cross e = (e.z, 0, -e.x)
        let ry = mul(half.x, abs(e.z)) + mul(half.z, abs(e.x));
        if axis_separates(mul(e.z, v0.x) - mul(e.x, v0.z), mul(e.z, v1.x) - mul(e.x, v1.z), mul(e.z, v2.x) - mul(e.x, v2.z), ry) {
            return false;
        }
        // z cross e = (-e.y, e.x, 0)
        let rz = mul(half.x, abs(e.y)) + mul(half.y, abs(e.x));
        if axis_separates(mul(e.x, v0.y) - mul(e.y, v0.x), mul(e.x, v1.y) - mul(e.y, v1.x), mul(e.x, v2.y) - mul(e.y, v2.x), rz) {
            return false;
        }
    }
    return true;
}
