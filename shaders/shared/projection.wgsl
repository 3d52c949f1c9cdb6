// Projections of the camera grid, as `camera_grid::projection` computes them. `GpuCamera`
// carries a projection kind, so the light-space (spherical) grid of shadow rays uses the same
// build and trace kernels as the pinhole camera of primary rays. Pinhole arithmetic matches
// the CPU bit for bit; the spherical one uses WGSL's trigonometry, which need not round like
// Rust's, and its footprints are padded by far more than that difference.

const PROJECTION_PINHOLE: u32 = 0u;
const PROJECTION_SPHERICAL: u32 = 1u;
// A kernel compiled for a projection kind: any, the camera's, read at run time.
const PROJECTION_ANY: u32 = 0xffffffffu;

const PI: f32 = 3.14159265358979323846;
const HALF_PI: f32 = 1.57079632679489661923;
// Angular padding of spherical footprints (`SPHERICAL_ANGLE_PAD`).
const SPHERICAL_ANGLE_PAD: f32 = 1e-4;
// Rounding allowance of a triangle's nearest distance, relative to its farthest corner's
// (`NEAREST_DISTANCE_PAD`).
const NEAREST_DISTANCE_PAD: f32 = 1e-6;

struct GpuCamera {
    eye: vec3<f32>,
    projection_kind: u32,
    forward: vec3<f32>,
    tan_half_fov_y: f32,
    right: vec3<f32>,
    width: u32,
    up: vec3<f32>,
    height: u32,
    // Spherical window, radians: azimuth min, max, elevation min, max. Pinhole: the
    // sub-window's place in the whole image and that image's size, pixels: x0, y0, W, H
    // (0, 0, width, height for a whole image; integers below 2^24, exact in f32).
    window: vec4<f32>,
    // Spherical: triangles whose nearest point is farther get no footprint.
    depth_limit: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// Screen rectangle and depth range of a triangle's visible part (`Footprint`), plus whether
// the triangle was binned at all.
struct GpuFootprint {
    x_min: f32,
    x_max: f32,
    y_min: f32,
    y_max: f32,
    depth_min: f32,
    depth_max: f32,
    binned: u32,
    _pad: u32,
}

fn unit3(v: vec3<f32>) -> vec3<f32> {
    return v / sqrt(dot3(v, v));
}

// Unit direction through the centre of pixel (x, y) (`Projection::pixel_ray`). Both
// kinds and a select, not a branch on the camera's kind: lavapipe would compile a kernel
// that branches on a uniform alone again at every dispatch (`tests/common/uniform_branches.rs`).
fn pixel_ray(camera: GpuCamera, x: u32, y: u32) -> vec3<f32> {
    return select(pinhole_pixel_ray(camera, x, y), spherical_pixel_ray(camera, x, y), camera.projection_kind == PROJECTION_SPHERICAL);
}

// `pixel_ray` of a pinhole camera, for kernels that know their camera is one.
fn pinhole_pixel_ray(camera: GpuCamera, x: u32, y: u32) -> vec3<f32> {
    // The whole image's pixel (x0 + x, y0 + y): the sums are exact.
    let w = camera.window.z;
    let h = camera.window.w;
    let sx = (2.0 * (f32(x) + camera.window.x + 0.5) / w - 1.0) * camera.tan_half_fov_y * w / h;
    let sy = (1.0 - 2.0 * (f32(y) + camera.window.y + 0.5) / h) * camera.tan_half_fov_y;
    return unit3(mul3(camera.right, sx) + mul3(camera.up, sy) + camera.forward);
}

// Depth per unit of ray parameter along a pixel ray (`Projection::depth_per_unit_t`).
fn depth_per_unit_t(camera: GpuCamera, dir: vec3<f32>) -> f32 {
    // Spherical: unit pixel rays, t is the distance from the light. A select, as in
    // `pixel_ray`.
    return select(dot3(dir, camera.forward), 1.0, camera.projection_kind == PROJECTION_SPHERICAL);
}

// Azimuth a0 + (a1 - a0) (x + 0.5) / W (0 = forward, pi/2 = right), elevation
// e1 - (e1 - e0) (y + 0.5) / H (pi/2 = up), over the window (a0, a1, e0, e1).
fn spherical_pixel_ray(camera: GpuCamera, x: u32, y: u32) -> vec3<f32> {
    let w = camera.window;
    let azimuth = w.x + (w.y - w.x) * (f32(x) + 0.5) / f32(camera.width);
    let elevation = w.w - (w.w - w.z) * (f32(y) + 0.5) / f32(camera.height);
    let horizontal = mul3(camera.forward, cos(azimuth)) + mul3(camera.right, sin(azimuth));
    return unit3(mul3(horizontal, cos(elevation)) + mul3(camera.up, sin(elevation)));
}

fn x_of_azimuth(camera: GpuCamera, azimuth: f32) -> f32 {
    return (azimuth - camera.window.x) / (camera.window.y - camera.window.x) * f32(camera.width);
}

fn y_of_elevation(camera: GpuCamera, elevation: f32) -> f32 {
    return (camera.window.w - elevation) / (camera.window.w - camera.window.z) * f32(camera.height);
}

// (azimuth, elevation) of a non-zero offset q from the light (`SphericalProjection::angles`).
fn spherical_angles(camera: GpuCamera, q: vec3<f32>) -> vec2<f32> {
    let azimuth = atan2(dot3(q, camera.right), dot3(q, camera.forward));
    let elevation = asin(clamp(dot3(q, camera.up) / sqrt(dot3(q, q)), -1.0, 1.0));
    return vec2<f32>(azimuth, elevation);
}

// Distance from the light (q's origin) to the segment a..b.
fn segment_distance(a: vec3<f32>, b: vec3<f32>) -> f32 {
    let e = b - a;
    let ee = dot3(e, e);
    var s = 0.0;
    if ee > 0.0 {
        s = clamp(-dot3(a, e) / ee, 0.0, 1.0);
    }
    let p = a + mul3(e, s);
    return sqrt(dot3(p, p));
}

// `projection::nearest_distance`: a lower bound of the triangle's distance from
// the light (corners q, normal n): the plane's distance where the light's foot on the plane
// lies inside the triangle, else the nearest edge's, less an allowance for its rounding
// (relative to the farthest corner). NaN falls back to 0.
fn spherical_nearest_distance(q: array<vec3<f32>, 3>, n: vec3<f32>, plane_distance: f32, depth_max: f32) -> f32 {
    let s0 = dot3(cross3(q[0], q[1]), n);
    let s1 = dot3(cross3(q[1], q[2]), n);
    let s2 = dot3(cross3(q[2], q[0]), n);
    let inside = (s0 >= 0.0 && s1 >= 0.0 && s2 >= 0.0) || (s0 <= 0.0 && s1 <= 0.0 && s2 <= 0.0);
    var nearest = plane_distance;
    if !inside {
        let edge = min(min(segment_distance(q[0], q[1]), segment_distance(q[1], q[2])), segment_distance(q[2], q[0]));
        nearest = edge - mul(NEAREST_DISTANCE_PAD, depth_max);
    }
    return select(0.0, nearest, nearest > 0.0);
}

// `SphericalProjection::footprint`: the cone around the mean vertex direction that holds
// the three vertex directions; the whole width when the cone holds a pole or crosses the
// seam, the whole image when it is a half space or wider; otherwise narrowed by the corners'
// and edges' angles (`tightened_spherical_footprint`). Depth between the triangle's nearest
// distance (`spherical_nearest_distance`) and its farthest vertex.
fn spherical_footprint(camera: GpuCamera, v: array<vec3<f32>, 3>, near_clip: f32) -> GpuFootprint {
    let q = array<vec3<f32>, 3>(v[0] - camera.eye, v[1] - camera.eye, v[2] - camera.eye);
    let distance = vec3<f32>(sqrt(dot3(q[0], q[0])), sqrt(dot3(q[1], q[1])), sqrt(dot3(q[2], q[2])));
    let depth_max = max(max(distance.x, distance.y), distance.z);
    if depth_max < near_clip {
        return empty_footprint();
    }
    let n = cross3(q[1] - q[0], q[2] - q[0]);
    // The plane distance can round an ulp above the nearest vertex distance for a small
    // triangle facing the light: never let it exceed depth_max. A NaN (degenerate triangle)
    // falls back to 0 through the explicit comparison, as `f32::max` does on the CPU.
    let plane_distance = abs(dot3(n, q[0])) / sqrt(dot3(n, n));
    let nearest_vertex = min(min(distance.x, distance.y), distance.z);
    let depth_min = min(spherical_nearest_distance(q, n, plane_distance, depth_max), nearest_vertex);
    if depth_min > camera.depth_limit {
        return empty_footprint();
    }
    var f = GpuFootprint(0.0, f32(camera.width), 0.0, f32(camera.height), depth_min, depth_max, 1u, 0u);
    if !(distance.x > 0.0 && distance.y > 0.0 && distance.z > 0.0) {
        return f;
    }
    let d0 = q[0] / distance.x;
    let d1 = q[1] / distance.y;
    let d2 = q[2] / distance.z;
    let sum = d0 + d1 + d2;
    if dot3(sum, sum) <= 1e-6 {
        return f;
    }
    let centre = unit3(sum);
    let cos_alpha = min(min(1.0, dot3(d0, centre)), min(dot3(d1, centre), dot3(d2, centre)));
    let alpha = acos(clamp(cos_alpha, -1.0, 1.0)) + SPHERICAL_ANGLE_PAD;
    if alpha >= HALF_PI {
        return f;
    }
    let angles = spherical_angles(camera, centre);
    let azimuth = angles.x;
    let elevation = angles.y;
    f.y_min = y_of_elevation(camera, elevation + alpha);
    f.y_max = y_of_elevation(camera, elevation - alpha);
    if abs(elevation) + alpha < HALF_PI {
        let sin_half_width = sin(alpha) / cos(elevation);
        if sin_half_width < 1.0 {
            let half_width = asin(sin_half_width) + SPHERICAL_ANGLE_PAD;
            let lo = azimuth - half_width;
            let hi = azimuth + half_width;
            if lo >= -PI && hi <= PI {
                f.x_min = x_of_azimuth(camera, lo);
                f.x_max = x_of_azimuth(camera, hi);
                f = tightened_spherical_footprint(camera, f, array<vec3<f32>, 3>(d0, d1, d2));
            }
        }
    }
    return f;
}

// `SphericalProjection::arc_elevation_extremes`: the lowest and highest elevation inside
// the great arc from unit direction a to b, where the arc's circle has its lowest or
// highest point there (+inf, -inf where it has none).
fn arc_elevation_extremes(camera: GpuCamera, a: vec3<f32>, b: vec3<f32>) -> vec2<f32> {
    var extremes = vec2<f32>(f32_infinity(), -f32_infinity());
    let n = cross3(a, b);
    // The circle's highest point, times |n|^2; its lowest is the opposite point.
    let top = mul3(camera.up, dot3(n, n)) - mul3(n, dot3(camera.up, n));
    if !(dot3(top, top) > 0.0) {
        return extremes;
    }
    let after_a = dot3(cross3(a, top), n);
    let before_b = dot3(cross3(top, b), n);
    let elevation = spherical_angles(camera, top).y;
    if after_a >= 0.0 && before_b >= 0.0 {
        extremes.y = elevation;
    }
    if after_a <= 0.0 && before_b <= 0.0 {
        extremes.x = -elevation;
    }
    return extremes;
}

// `SphericalProjection::tightened`: within a cap that holds no pole and does not cross the
// seam, the directions to the triangle (a spherical triangle bounded by three great arcs)
// reach their azimuth extremes at corners (azimuth is monotone along such an arc) and their
// elevation extremes at corners or at an arc's highest or lowest point; the padded box of
// those narrows the cap's footprint (much, for long thin triangles). NaN leaves the cap's.
fn tightened_spherical_footprint(camera: GpuCamera, cap: GpuFootprint, d: array<vec3<f32>, 3>) -> GpuFootprint {
    var azimuth = vec2<f32>(f32_infinity(), -f32_infinity());
    var elevation = vec2<f32>(f32_infinity(), -f32_infinity());
    for (var i = 0u; i < 3u; i++) {
        let angles = spherical_angles(camera, d[i]);
        azimuth = vec2<f32>(min(azimuth.x, angles.x), max(azimuth.y, angles.x));
        let arc = arc_elevation_extremes(camera, d[i], d[(i + 1u) % 3u]);
        elevation = vec2<f32>(min(min(elevation.x, angles.y), arc.x), max(max(elevation.y, angles.y), arc.y));
    }
    var f = cap;
    let x_min = x_of_azimuth(camera, azimuth.x - SPHERICAL_ANGLE_PAD);
    let x_max = x_of_azimuth(camera, azimuth.y + SPHERICAL_ANGLE_PAD);
    let y_min = y_of_elevation(camera, elevation.y + SPHERICAL_ANGLE_PAD);
    let y_max = y_of_elevation(camera, elevation.x - SPHERICAL_ANGLE_PAD);
    if x_min > f.x_min {
        f.x_min = x_min;
    }
    if x_max < f.x_max {
        f.x_max = x_max;
    }
    if y_min > f.y_min {
        f.y_min = y_min;
    }
    if y_max < f.y_max {
        f.y_max = y_max;
    }
    return f;
}

fn camera_space(camera: GpuCamera, p: vec3<f32>) -> vec3<f32> {
    let q = p - camera.eye;
    return vec3<f32>(dot3(q, camera.right), dot3(q, camera.up), dot3(q, camera.forward));
}

// The whole image's screen point, less the sub-window's corner (products guarded so the
// subtraction does not fuse with them).
fn screen_of_camera_point(camera: GpuCamera, c: vec3<f32>) -> vec2<f32> {
    let w = camera.window.z;
    let h = camera.window.w;
    let half_width = camera.tan_half_fov_y * w / h;
    let x = mul((c.x / c.z / half_width + 1.0) * 0.5, w) - camera.window.x;
    let y = mul((1.0 - c.y / c.z / camera.tan_half_fov_y) * 0.5, h) - camera.window.y;
    return vec2<f32>(x, y);
}

fn empty_footprint() -> GpuFootprint {
    return GpuFootprint(f32_infinity(), -f32_infinity(), f32_infinity(), -f32_infinity(), f32_infinity(), -f32_infinity(), 0u, 0u);
}

fn add_to_footprint(f: ptr<function, GpuFootprint>, camera: GpuCamera, c: vec3<f32>) {
    let s = screen_of_camera_point(camera, c);
    (*f).x_min = min((*f).x_min, s.x);
    (*f).x_max = max((*f).x_max, s.x);
    (*f).y_min = min((*f).y_min, s.y);
    (*f).y_max = max((*f).y_max, s.y);
    (*f).depth_min = min((*f).depth_min, c.z);
    (*f).depth_max = max((*f).depth_max, c.z);
    (*f).binned = 1u;
}

// Edge a..b of the Sutherland-Hodgman clip to z >= near_clip: a if it is in front, and the
// cut point (z = near exactly) if the edge crosses the plane.
fn add_clipped_edge(f: ptr<function, GpuFootprint>, camera: GpuCamera, a: vec3<f32>, b: vec3<f32>, near_clip: f32) {
    let a_in = a.z >= near_clip;
    let b_in = b.z >= near_clip;
    if a_in {
        add_to_footprint(f, camera, a);
    }
    if a_in != b_in {
        let s = (near_clip - a.z) / (b.z - a.z);
        var p = a + mul3(b - a, s);
        p.z = near_clip;
        add_to_footprint(f, camera, p);
    }
}

// Pinhole footprint: Sutherland-Hodgman clip of the camera-space triangle to z >= near_clip
// (`clip_to_near_plane`) and the bounds of the projected polygon. `binned` stays 0 when
// nothing is in front of the near plane. The edges are spelled out rather than looped over
// a private array, whose dynamic indexing llvmpipe turns into memory accesses.
fn pinhole_footprint(camera: GpuCamera, v: array<vec3<f32>, 3>, near_clip: f32) -> GpuFootprint {
    let c0 = camera_space(camera, v[0]);
    let c1 = camera_space(camera, v[1]);
    let c2 = camera_space(camera, v[2]);
    var f = empty_footprint();
    add_clipped_edge(&f, camera, c0, c1, near_clip);
    add_clipped_edge(&f, camera, c1, c2, near_clip);
    add_clipped_edge(&f, camera, c2, c0, near_clip);
    return f;
}

// The footprint under the camera's projection kind; an unknown kind bins nothing. Both
// kinds and selects, as in `pixel_ray`.
fn projection_footprint(camera: GpuCamera, v: array<vec3<f32>, 3>, near_clip: f32) -> GpuFootprint {
    let spherical = select_footprint(empty_footprint(), spherical_footprint(camera, v, near_clip), camera.projection_kind == PROJECTION_SPHERICAL);
    return select_footprint(spherical, pinhole_footprint(camera, v, near_clip), camera.projection_kind == PROJECTION_PINHOLE);
}

fn select_footprint(f: GpuFootprint, t: GpuFootprint, condition: bool) -> GpuFootprint {
    return GpuFootprint(
        select(f.x_min, t.x_min, condition),
        select(f.x_max, t.x_max, condition),
        select(f.y_min, t.y_min, condition),
        select(f.y_max, t.y_max, condition),
        select(f.depth_min, t.depth_min, condition),
        select(f.depth_max, t.depth_max, condition),
        select(f.binned, t.binned, condition),
        0u,
    );
}
