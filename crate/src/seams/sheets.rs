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
//!
//! The sides still share their welded vertices, so a cut inside a chart ([`super::Cut::slits`], a welded
//! edge) opens both sides where both use that edge: a two-sided tube whose sides the executor opens along
//! the same line gives one island per side (`tests/seams.rs`); sides opened along different lines would each
//! be cut twice (two islands per side, each valid).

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
    let n = faces.len();
    let tri = |l: usize| mesh.faces[faces[l] as usize];
    let proper = |t: [u32; 3]| t[0] != t[1] && t[1] != t[2] && t[0] != t[2];
    // every proper face (local index) by its triangle, sorted: a face's twins are the run of its reverse
    let mut keyed: Vec<([u32; 3], u32)> = (0..n)
        .filter(|&l| proper(tri(l)))
        .map(|l| (canonical(tri(l)), l as u32))
        .collect();
    crate::sort::sort(&mut keyed);
    // the twin of each face, paired one to one in face order
    let mut twin = vec![u32::MAX; n];
    let mut any = false;
    for l in 0..n {
        let t = tri(l);
        if twin[l] != u32::MAX || !proper(t) {
            continue;
        }
        let key = canonical([t[2], t[1], t[0]]);
        let run = &keyed[keyed.partition_point(|e| e.0 < key)..];
        let free = run
            .iter()
            .take_while(|e| e.0 == key)
            .find(|e| twin[e.1 as usize] == u32::MAX && e.1 as usize != l);
        if let Some(&(_, m)) = free {
            twin[l] = m;
            twin[m as usize] = l as u32;
            any = true;
        }
    }
    if !any {
        return vec![faces.to_vec()];
    }
    // the sides: twin faces joined across edges they use in opposite directions, twins never
    let paired: Vec<u32> = (0..n as u32)
        .filter(|&l| twin[l as usize] != u32::MAX)
        .collect();
    let mut uses = crate::mesh::edge_uses(paired.iter().map(|&l| tri(l as usize)));
    uses.iter_mut().for_each(|u| u.1 = paired[u.1 as usize]);
    let mut uf = UnionFind::new(n);
    for edge in uses.chunk_by(|x, y| x.0 == y.0) {
        for &(_, f, _) in edge.iter().filter(|x| x.2) {
            // the one face across this edge, the other way round, that is not f's twin
            let mut across = edge
                .iter()
                .filter(|x| !x.2 && x.1 != twin[f as usize])
                .map(|x| x.1);
            if let (Some(g), None) = (across.next(), across.next()) {
                uf.union(f, g);
            }
        }
    }
    // two colours over the pieces (by their root face), the twins of every pair apart, breadth first
    let mut links: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n]; // piece -> (other piece, face)
    for l in (0..n).filter(|&l| twin[l] != u32::MAX) {
        let (p, q) = (uf.find(l as u32), uf.find(twin[l]));
        links[p as usize].push((q, l as u32));
    }
    let mut colour: Vec<Option<bool>> = vec![None; n];
    let mut consistent = true;
    for start in (0..n).filter(|&p| !links[p].is_empty()) {
        if colour[start].is_some() {
            continue;
        }
        // the piece's component of the pairing graph, coloured; then the colour with the later faces is
        // the back (false: front)
        let mut comp = vec![start];
        colour[start] = Some(false);
        let mut i = 0;
        while i < comp.len() {
            let p = comp[i];
            i += 1;
            let want = colour[p] != Some(true);
            for &(q, _) in &links[p] {
                match colour[q as usize] {
                    None => {
                        colour[q as usize] = Some(want);
                        comp.push(q as usize);
                    }
                    Some(c) if c != want => consistent = false,
                    Some(_) => {}
                }
            }
        }
        let (mut later, mut pairs) = (0, 0);
        for &p in &comp {
            for &(_, l) in &links[p] {
                pairs += 1;
                let back = colour[p] == Some(true);
                later += (back && faces[l as usize] > faces[twin[l as usize] as usize]) as usize;
            }
        }
        // each pair was counted from both of its faces' pieces
        if later * 4 < pairs {
            for &p in &comp {
                colour[p] = colour[p].map(|c| !c);
            }
        }
    }
    let (mut front, mut rear) = (Vec::new(), Vec::new());
    for (l, &f) in faces.iter().enumerate() {
        let back = twin[l] != u32::MAX
            && if consistent {
                colour[uf.find(l as u32) as usize] == Some(true)
            } else {
                // no two-colouring (twin pieces that meet in odd cycles): each pair's later face
                f > faces[twin[l] as usize]
            };
        if back {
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
