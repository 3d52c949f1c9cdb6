// Chunked kernels: each invocation handles `items` consecutive elements. A chunk that lies
// wholly below the element count and holds a multiple of 4 elements (so it starts on a vec4
// boundary) is read four words at a time through a vec4 view of the same buffer: on llvmpipe
// one vec4 gather costs about what one u32 gather does. Other chunks (the last, partial one)
// are read a word at a time. Callers guarantee first < n.
fn whole_quad_chunk(first: u32, n: u32, items: u32) -> bool {
    return items % 4u == 0u && n - first >= items;
}
