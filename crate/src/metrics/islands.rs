//! Islands (connected components of triangles sharing a UV vertex) and their orientation.

use crate::mesh::UnionFind;

/// Island id per face (ids `0..count`, numbered in order of first face) and the island count.
///
/// Faces for which `usable(f)` is false, or that index past `n_uv` vertices, get `u32::MAX` and join no island.
pub(crate) fn label(
    uv_faces: &[[u32; 3]],
    n_uv: usize,
    usable: impl Fn(usize) -> bool,
) -> (Vec<u32>, usize) {
    let mut dsu = UnionFind::new(n_uv);
    let ok = |f: usize| usable(f) && uv_faces[f].iter().all(|&i| (i as usize) < n_uv);
    for (f, t) in uv_faces.iter().enumerate() {
        if ok(f) {
            dsu.union(t[0], t[1]);
            dsu.union(t[0], t[2]);
        }
    }
    let mut id_of_root = vec![u32::MAX; n_uv];
    let mut count = 0u32;
    let ids = uv_faces
        .iter()
        .enumerate()
        .map(|(f, t)| {
            if !ok(f) {
                return u32::MAX;
            }
            let r = dsu.find(t[0]) as usize;
            if id_of_root[r] == u32::MAX {
                id_of_root[r] = count;
                count += 1;
            }
            id_of_root[r]
        })
        .collect();
    (ids, count as usize)
}
