// Projections of the camera grid, as `camera_grid::projection` computes them. `GpuCamera`
// carries a projection kind so that the light-space (spherical) grid can reuse the same build
// and trace kernels; only the pinhole kind exists so far.

const PROJECTION_PINHOLE: u32 = 0u;

struct GpuCamera {
    eye: vec3<f32>,
    projection_kind: u32,
    forward: vec3<f32>,
    tan_half_fov_y: f32,
    right: vec3<f32>,
    width: u32,
    up: vec3<f32>,
    height: u32,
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

// Unit direction through the centre of pixel (x, y) (`Projection::pixel_ray`).
fn pixel_ray(camera: GpuCamera, x: u32, y: u32) -> vec3<f32> {
    let w = f32(camera.width);
    let h = f32(camera.height);
    let sx = (2.0 * (f32(x) + 0.5) / w - 1.0) * camera.tan_half_fov_y * w / h;
    let sy = (1.0 - 2.0 * (f32(y) + 0.5) / h) * camera.tan_half_fov_y;
    return unit3(mul3(camera.right, sx) + mul3(camera.up, sy) + camera.forward);
}

// Depth per unit of ray parameter along a pixel ray (`Projection::depth_per_unit_t`).
fn depth_per_unit_t(camera: GpuCamera, dir: vec3<f32>) -> f32 {
    return dot3(dir, camera.forward);
}

fn camera_space(camera: GpuCamera, p: vec3<f32>) -> vec3<f32> {
    let q = p - camera.eye;
    return vec3<f32>(dot3(q, camera.right), dot3(q, camera.up), dot3(q, camera.forward));
}

fn screen_of_camera_point(camera: GpuCamera, c: vec3<f32>) -> vec2<f32> {
    let w = f32(camera.width);
    let h = f32(camera.height);
    let half_width = camera.tan_half_fov_y * w / h;
    let x = (c.x / c.z / half_width + 1.0) * 0.5 * w;
    let y = (1.0 - c.y / c.z / camera.tan_half_fov_y) * 0.5 * h;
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

// Pinhole footprint: Sutherland-Hodgman clip of the camera-space triangle to z >= near_clip
// (`clip_to_near_plane`, cut points get z = near exactly) and the bounds of the projected
// polygon. `binned` stays 0 when nothing is in front of the near plane.
fn pinhole_footprint(camera: GpuCamera, v: array<vec3<f32>, 3>, near_clip: f32) -> GpuFootprint {
    var c = array<vec3<f32>, 3>(
        camera_space(camera, v[0]),
        camera_space(camera, v[1]),
        camera_space(camera, v[2]),
    );
    var f = empty_footprint();
    for (var i = 0u; i < 3u; i++) {
        let a = c[i];
        let b = c[(i + 1u) % 3u];
        let a_in = a.z >= near_clip;
        let b_in = b.z >= near_clip;
        if a_in {
            add_to_footprint(&f, camera, a);
        }
        if a_in != b_in {
            let s = (near_clip - a.z) / (b.z - a.z);
            var p = a + mul3(b - a, s);
            p.z = near_clip;
            add_to_footprint(&f, camera, p);
        }
    }
    return f;
}

// The footprint under the camera's projection kind; an unknown kind bins nothing. The
// spherical light projection joins here (and in `pixel_ray` and `depth_per_unit_t`).
fn projection_footprint(camera: GpuCamera, v: array<vec3<f32>, 3>, near_clip: f32) -> GpuFootprint {
    if camera.projection_kind == PROJECTION_PINHOLE {
        return pinhole_footprint(camera, v, near_clip);
    }
    return empty_footprint();
}
