//! Two-sided geometry: faces that repeat another face's three vertices in the opposite order (a cape, a
//! banner or a leaf modelled with a back side) make every edge they share non-manifold (four faces), so the
//! seams would cut each such face out on its own. [`sheets`] puts the back side of every such pair into a
//! sheet of its own, so that both sides are manifold surfaces that [`super::cut`] cuts like any other, and
//! each side flattens into islands of its own (the back's mirrored, neither flipped).
//!
//! The twins are paired face by face; the two sides are then told apart by how the twin faces connect: across
//! an edge, two faces that use it in opposite directions and are not twins belong to one side (at a shared
//! edge inside the two-sided part, each front face pairs with the other front face, each back face with the
//! other back face). The pieces that result are coloured in two so that the twins of every pair differ; the
//! colour holding the later faces (the ones a modeller's "duplicate and flip" appends) is the back.

use rustc_hash::FxHashMap as HashMap;

use crate::mesh::UnionFind;
use crate::Mesh;

/// `t` rotated to start at its smallest vertex (the same triangle with the same orientation).
fn canonical(t: [u32; 3]) -> [u32; 3] {
    let k = (0..3).min_by_key(|&k| t[k]).unwrap_or(0);
    [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
}

/// `faces` (mesh face ids) as the sheets to cut apart: `[faces]` when no face has an opposite twin, else the
/// faces without the back side, then the back side (see the module docs). Every face is in exactly one.
pub fn sheets(mesh: &Mesh, faces: &[u32]) -> Vec<Vec<u32>> {
    let tri = |l: usize| mesh.faces[faces[l] as usize];
    // the twin of each face (local index), paired one to one in face order
    let mut by_key: HashMap<[u32; 3], Vec<u32>> = HashMap::default();
    for l in 0..faces.len() {
        let t = tri(l);
        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
            by_key.entry(canonical(t)).or_default().push(l as u32);
        }
    }
    let mut twin = vec![u32::MAX; faces.len()];
    let mut any = false;
    for l in 0..faces.len() {
        if twin[l] != u32::MAX {
            continue;
        }
        let t = tri(l);
        let Some(others) = by_key.get_mut(&canonical([t[2], t[1], t[0]])) else {
            continue;
        };
        if let Some(k) = others
            .iter()
            .position(|&m| twin[m as usize] == u32::MAX && m as usize != l)
        {
            let m = others.swap_remove(k);
            twin[l] = m;
            twin[m as usize] = l as u32;
            any = true;
        }
    }
    if !any {
        return vec![faces.to_vec()];
    }
    // the sides: twin faces joined across edges they use in opposite directions, twins never
    let mut users: HashMap<[u32; 2], Vec<(u32, bool)>> = HashMap::default();
    for l in (0..faces.len()).filter(|&l| twin[l] != u32::MAX) {
        let t = tri(l);
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            users
                .entry([a.min(b), a.max(b)])
                .or_default()
                .push((l as u32, a < b));
        }
    }
    let mut uf = UnionFind::new(faces.len());
    let mut keys: Vec<&[u32; 2]> = users.keys().collect();
    crate::sort::sort(&mut keys);
    for key in keys {
        let u = &users[key];
        let fwd: Vec<u32> = u.iter().filter(|x| x.1).map(|x| x.0).collect();
        let bwd: Vec<u32> = u.iter().filter(|x| !x.1).map(|x| x.0).collect();
        for &f in &fwd {
            // the one face across this edge, the other way round, that is not f's twin
            let mut across = bwd.iter().filter(|&&g| twin[f as usize] != g);
            if let (Some(&g), None) = (across.next(), across.next()) {
                uf.union(f, g);
            }
        }
    }
    // two colours over the pieces, the twins of every pair apart (breadth first from each uncoloured piece)
    let mut colour: HashMap<u32, bool> = HashMap::default();
    let mut links: HashMap<u32, Vec<(u32, u32)>> = HashMap::default(); // piece -> (other piece, face)
    for l in (0..faces.len()).filter(|&l| twin[l] != u32::MAX) {
        let (p, q) = (uf.find(l as u32), uf.find(twin[l]));
        links.entry(p).or_default().push((q, l as u32));
    }
    let mut pieces: Vec<u32> = links.keys().copied().collect();
    crate::sort::sort(&mut pieces);
    let mut consistent = true;
    for &start in &pieces {
        if colour.contains_key(&start) {
            continue;
        }
        // the piece's component of the pairing graph, coloured; then the colour with the later faces is
        // the back (false: front)
        let mut comp = vec![start];
        colour.insert(start, false);
        let mut i = 0;
        while i < comp.len() {
            let p = comp[i];
            i += 1;
            for &(q, _) in &links[&p] {
                let want = !colour[&p];
                match colour.get(&q) {
                    None => {
                        colour.insert(q, want);
                        comp.push(q);
                    }
                    Some(&c) if c != want => consistent = false,
                    Some(_) => {}
                }
            }
        }
        let later = comp
            .iter()
            .flat_map(|p| links[p].iter().map(|&(_, l)| l))
            .filter(|&l| faces[l as usize] > faces[twin[l as usize] as usize])
            .filter(|&l| colour[&uf.find(l)])
            .count();
        let pairs = comp.iter().map(|p| links[p].len()).sum::<usize>() / 2;
        if later * 2 < pairs {
            for p in &comp {
                colour.entry(*p).and_modify(|c| *c = !*c);
            }
        }
    }
    let mut back = |l: usize| {
        twin[l] != u32::MAX
            && if consistent {
                colour[&uf.find(l as u32)]
            } else {
                // no two-colouring (twin pieces that meet in odd cycles): each pair's later face
                faces[l] > faces[twin[l] as usize]
            }
    };
    let (mut front, mut rear) = (Vec::new(), Vec::new());
    for (l, &f) in faces.iter().enumerate() {
        if back(l) {
            rear.push(f);
        } else {
            front.push(f);
        }
    }
    vec![front, rear]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    /// A `n × 1` strip of quads in the plane z = 0, its faces counter-clockwise from +z, and (with `back`)
    /// every face again in the opposite order, appended.
    fn strip(n: u32, back: bool) -> Mesh {
        let p: Vec<Vec3> = (0..=n)
            .flat_map(|i| [Vec3::new(i as f32, 0.0, 0.0), Vec3::new(i as f32, 1.0, 0.0)])
            .collect();
        let mut f: Vec<[u32; 3]> = (0..n)
            .flat_map(|i| {
                let (a, b, c, d) = (2 * i, 2 * i + 2, 2 * i + 3, 2 * i + 1);
                [[a, b, c], [a, c, d]]
            })
            .collect();
        if back {
            let rev: Vec<[u32; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
            f.extend(rev);
        }
        Mesh::from_triangles(&p, &f, None).unwrap()
    }

    #[test]
    fn one_sided_faces_are_one_sheet() {
        let m = strip(4, false);
        let all: Vec<u32> = (0..m.faces.len() as u32).collect();
        assert_eq!(sheets(&m, &all), vec![all]);
    }

    #[test]
    fn the_back_side_of_a_two_sided_strip_is_a_sheet_of_its_own() {
        let m = strip(4, true);
        let all: Vec<u32> = (0..16).collect();
        let s = sheets(&m, &all);
        assert_eq!(s, vec![(0..8).collect::<Vec<u32>>(), (8..16).collect()]);
        // listed back first, or interleaved: the later face of each pair is still the back, and each side
        // stays whole (front faces never land on the back's sheet)
        let interleaved: Vec<u32> = (0..8).flat_map(|i| [i, i + 8]).collect();
        assert_eq!(sheets(&m, &interleaved)[1], (8..16).collect::<Vec<u32>>());
    }

    #[test]
    fn a_two_sided_flap_on_a_one_sided_surface_splits_off_its_back_only() {
        // the strip's first two quads one-sided, the last two with a back side
        let m = strip(4, true);
        let faces: Vec<u32> = (0..8).chain(12..16).collect();
        let s = sheets(&m, &faces);
        assert_eq!(s, vec![(0..8).collect::<Vec<u32>>(), (12..16).collect()]);
    }

    #[test]
    fn cutting_a_two_sided_strip_gives_two_islands() {
        let m = strip(6, true);
        let all: Vec<u32> = (0..m.faces.len() as u32).collect();
        for mode in [
            super::super::SeamMode::Learned,
            super::super::SeamMode::Heuristic,
        ] {
            let opts = super::super::SeamOptions {
                mode,
                ..Default::default()
            };
            let cut = super::super::cut(&m, &all, &opts).unwrap();
            assert_eq!(cut.charts.len(), 2, "{mode:?}: {:?}", cut.charts);
        }
    }

    #[test]
    fn a_two_sided_strip_unwraps_into_two_islands_without_a_flip() {
        let m = strip(6, true);
        let opts = crate::unwrap::UnwrapOptions {
            reseam: true,
            method: crate::Method::LSCM_RECTIFY,
            ..Default::default()
        };
        let out = crate::unwrap::unwrap_mesh(&m, &opts).unwrap();
        assert_eq!(out.charts.len(), 2);
        for (f, uvf) in out.layout.faces.iter().enumerate() {
            let area = crate::signed_area_2d(&out.layout.uv, uvf);
            assert!(area > 0.0, "face {f}: UV area {area}");
        }
    }
}
