// The one read of a rest-pose vertex (`DeformVertex`, 80 bytes). Their buffer may be larger
// than one storage binding, so it is bound as two windows of one buffer
// (`kernel::first_window`): `rest_vertices` holds the first vertices, whole, and
// `rest_vertices_high` the rest. Importers declare both.

#import "shared/scene_types.wgsl"

fn rest_vertex(i: u32) -> DeformVertex {
    // Every vertex of a scene that fits one binding is in the first window: one compare.
    let first = arrayLength(&rest_vertices);
    if i < first {
        return rest_vertices[i];
    }
    return rest_vertices_high[i - first];
}
