// The one read of a rest-pose vertex (`DeformVertex`, 80 bytes). Their buffer may be larger
// than one storage binding, so it is bound as two windows of one buffer (`kernel::WINDOWED`):
// `rest_vertices` holds the first vertices, whole, and `rest_vertices_high` the rest.
// Importers declare both.

#import "shared/scene_types.wgsl"

#import "shared/windows.wgsl"

fn rest_vertex(i: u32) -> DeformVertex {
    let first = arrayLength(&rest_vertices);
    if !WINDOWS_SPLIT || i < first {
        return rest_vertices[i];
    }
    return rest_vertices_high[i - first];
}
