// One ray of a batch (`uniform_grid::Ray`, 32 bytes, the layout of `gridrt trace`'s RAYS file):
// the ray is origin + t * direction for t_min < t < t_max; the direction need not be unit.

struct Ray {
    origin: vec3<f32>,
    t_min: f32,
    direction: vec3<f32>,
    t_max: f32,
}
