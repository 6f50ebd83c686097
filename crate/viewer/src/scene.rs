//! The renderer-independent part of the 3D view: camera, vertex data, texture. Everything here is plain
//! data and runs (and is tested) natively.

use glam::{Mat4, Vec3};

/// Floats per vertex: position (3), normal (3), uv (2), highlighted (1), uv valid (1).
pub const VERTEX_FLOATS: usize = 10;
/// Bytes per vertex in the GPU buffer.
pub const VERTEX_BYTES: usize = VERTEX_FLOATS * 4;
/// Side of the checker texture's top mip level.
pub const CHECKER_SIZE: u32 = 512;
/// The view's background (linear RGB, as the shader writes colours).
pub const BACKGROUND: [f64; 3] = [0.96, 0.96, 0.97];
/// Floats per seam segment (one GPU instance): its two ends, xyz each.
pub const SEAM_FLOATS: usize = 6;
/// Bytes per seam segment in the GPU buffer.
pub const SEAM_BYTES: usize = SEAM_FLOATS * 4;

/// A camera orbiting a mesh's bounding-box centre: drag turns it, the wheel moves it closer or away.
#[derive(Clone, Debug, PartialEq)]
pub struct Orbit {
    /// Turn about the vertical axis, radians.
    pub yaw: f32,
    /// Elevation, radians, within ±[`Orbit::MAX_PITCH`].
    pub pitch: f32,
    /// Distance from the centre.
    pub dist: f32,
    /// What the camera looks at.
    pub center: Vec3,
    /// Half the bounding box's diagonal (at least a tiny positive number).
    pub radius: f32,
}

impl Default for Orbit {
    fn default() -> Self {
        Orbit {
            yaw: 0.7,
            pitch: 0.35,
            dist: 2.6,
            center: Vec3::ZERO,
            radius: 1.0,
        }
    }
}

impl Orbit {
    /// Pitch stops just short of the poles, where "up" would flip.
    pub const MAX_PITCH: f32 = 1.5;
    /// Radians per pixel of drag.
    pub const TURN: f32 = 0.01;

    /// Frame `positions` (xyz triples; non-finite ones are ignored), keeping the current angles.
    pub fn fit(&mut self, positions: &[f32]) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for p in positions.chunks_exact(3) {
            let p = Vec3::new(p[0], p[1], p[2]);
            if p.is_finite() {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        if lo.x > hi.x {
            (lo, hi) = (Vec3::splat(-1.0), Vec3::splat(1.0));
        }
        self.center = (lo + hi) * 0.5;
        let r = (hi - lo).length() * 0.5;
        self.radius = if r.is_finite() { r.max(1e-6) } else { 1.0 };
        self.dist = self.radius * 2.6;
    }

    /// Turn by a pointer drag of (`dx`, `dy`) pixels.
    pub fn rotate(&mut self, dx: f32, dy: f32) {
        if !(dx.is_finite() && dy.is_finite()) {
            return;
        }
        self.yaw -= dx * Self::TURN;
        self.pitch = (self.pitch + dy * Self::TURN).clamp(-Self::MAX_PITCH, Self::MAX_PITCH);
    }

    /// Move closer (negative `delta`, wheel pixels) or away, between 0.3 and 20 radii.
    pub fn zoom(&mut self, delta: f32) {
        if !delta.is_finite() {
            return;
        }
        self.dist =
            (self.dist * (delta * 0.001).exp()).clamp(self.radius * 0.3, self.radius * 20.0);
    }

    /// Where the camera is.
    pub fn eye(&self) -> Vec3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        self.center + self.dist * Vec3::new(cp * sy, sp, cp * cy)
    }

    /// Projection × view for a viewport of this aspect ratio, depth in [0, 1] as WebGPU (and wgpu on
    /// WebGL2) expects.
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        let view = glam::camera::rh::view::look_at_mat4(self.eye(), self.center, Vec3::Y);
        // WebGPU's clip space: z in [0, 1], y up (glam calls it "directx")
        let proj = glam::camera::rh::proj::directx::perspective(
            0.8,
            aspect,
            self.radius * 0.01,
            self.dist + self.radius * 4.0,
        );
        proj * view
    }
}

/// A mesh as the view draws it: per face corner, so UVs and highlight can change without the positions.
#[derive(Clone, Debug, Default)]
pub struct ViewMesh {
    /// xyz per corner.
    corners: Vec<f32>,
    /// xyz per corner.
    normals: Vec<f32>,
    /// The edges two or more faces share, for [`ViewMesh::seams`].
    edges: SharedEdges,
}

impl ViewMesh {
    /// From vertex `positions` (xyz), triangle `indices` and per-corner `normals` (xyz per index), as the
    /// engine's `meshData()` gives them. Wrong lengths or an index out of range are an error.
    pub fn new(positions: &[f32], indices: &[u32], normals: &[f32]) -> Result<ViewMesh, String> {
        if !positions.len().is_multiple_of(3) {
            return Err(format!(
                "positions: {} floats is not a whole number of xyz triples",
                positions.len()
            ));
        }
        if !indices.len().is_multiple_of(3) {
            return Err(format!(
                "indices: {} is not a whole number of triangles",
                indices.len()
            ));
        }
        if normals.len() != indices.len() * 3 {
            return Err(format!(
                "normals: {} floats for {} face corners (want 3 per corner)",
                normals.len(),
                indices.len()
            ));
        }
        let n = positions.len() / 3;
        let mut corners = Vec::with_capacity(indices.len() * 3);
        for &i in indices {
            let i = i as usize;
            if i >= n {
                return Err(format!("index {i} is out of range for {n} vertices"));
            }
            corners.extend_from_slice(&positions[i * 3..i * 3 + 3]);
        }
        Ok(ViewMesh {
            corners,
            normals: normals.to_vec(),
            edges: SharedEdges::new(indices),
        })
    }

    /// The seam segments of the layout `uv` (u, v per corner), as GPU instance data: [`SEAM_FLOATS`]
    /// little-endian f32 per segment (see [`SharedEdges::seams`]). A wrong length is an error.
    pub fn seams(&self, uv: &[f32]) -> Result<Vec<u8>, String> {
        let m = self.corners();
        if uv.len() != m * 2 {
            return Err(format!(
                "uv: {} floats for {m} face corners (want 2 per corner)",
                uv.len()
            ));
        }
        let mut out = Vec::new();
        for [a, b] in self.edges.seams(uv) {
            for c in [a, b] {
                for k in 0..3 {
                    out.extend_from_slice(&self.corners[c as usize * 3 + k].to_le_bytes());
                }
            }
        }
        Ok(out)
    }

    /// Number of face corners (three per triangle).
    pub fn corners(&self) -> usize {
        self.corners.len() / 3
    }

    /// Corner positions, xyz each.
    pub fn positions(&self) -> &[f32] {
        &self.corners
    }

    /// The interleaved vertex data ([`VERTEX_FLOATS`] per corner, little-endian f32 bytes) for UVs `uv`
    /// (u, v per corner, v up as the engine gives them; `None`: untextured) and the per-face highlight
    /// `faces` (non-zero: highlighted; `None`: no highlight). A UV that is not finite draws the face
    /// untextured; wrong lengths are an error.
    pub fn vertices(&self, uv: Option<&[f32]>, faces: Option<&[u8]>) -> Result<Vec<u8>, String> {
        let m = self.corners();
        if let Some(uv) = uv {
            if uv.len() != m * 2 {
                return Err(format!(
                    "uv: {} floats for {m} face corners (want 2 per corner)",
                    uv.len()
                ));
            }
        }
        if let Some(f) = faces {
            if f.len() != m / 3 {
                return Err(format!(
                    "highlight: {} entries for {} faces",
                    f.len(),
                    m / 3
                ));
            }
        }
        let mut out = Vec::with_capacity(m * VERTEX_BYTES);
        let mut push = |x: f32| out.extend_from_slice(&x.to_le_bytes());
        for c in 0..m {
            for k in 0..3 {
                push(self.corners[c * 3 + k]);
            }
            for k in 0..3 {
                push(self.normals[c * 3 + k]);
            }
            let (u, v) = uv.map_or((0.0, 0.0), |uv| (uv[c * 2], uv[c * 2 + 1]));
            let valid = uv.is_some() && u.is_finite() && v.is_finite();
            // v up in the engine; textures are addressed with t down from the top row, as glTF does
            let (u, t) = if valid { (u, 1.0 - v) } else { (0.0, 0.0) };
            push(u);
            push(t);
            push(if faces.is_some_and(|f| f[c / 3] != 0) {
                1.0
            } else {
                0.0
            });
            push(if valid { 1.0 } else { 0.0 });
        }
        Ok(out)
    }
}

/// The edges of a triangle mesh with the face corners at their two ends: what [`SharedEdges::seams`] needs
/// to find a layout's seams (among the edges two or more faces share) quickly, again for every new layout
/// of the same mesh.
#[derive(Clone, Debug, Default)]
pub struct SharedEdges {
    /// Per face side: (lower vertex, higher vertex, corner at the lower, corner at the higher), sorted, so
    /// the sides of one edge are neighbours (an edge with one side is on the boundary).
    sides: Vec<[u32; 4]>,
}

impl SharedEdges {
    /// From triangle `indices` (three vertex indices per face; corner `c` is `indices[c]`). Degenerate
    /// edges (both ends the same vertex) are left out.
    pub fn new(indices: &[u32]) -> SharedEdges {
        let mut sides = Vec::with_capacity(indices.len());
        for f in 0..indices.len() / 3 {
            let c0 = (f * 3) as u32;
            for k in 0..3u32 {
                let (ca, cb) = (c0 + k, c0 + (k + 1) % 3);
                let (a, b) = (indices[ca as usize], indices[cb as usize]);
                match a.cmp(&b) {
                    std::cmp::Ordering::Less => sides.push([a, b, ca, cb]),
                    std::cmp::Ordering::Greater => sides.push([b, a, cb, ca]),
                    std::cmp::Ordering::Equal => {}
                }
            }
        }
        // sorted by (lower, higher vertex): two stable counting sorts, by the higher then by the lower
        let n = indices.iter().max().map_or(0, |&m| m as usize + 1);
        let sides = by_vertex(&by_vertex(&sides, 1, n), 0, n);
        SharedEdges { sides }
    }

    /// The seams of the layout `uv` (u, v per face corner, at least two floats per corner the indices
    /// name): the interior edges whose faces do not all have the same UV coordinates at both ends. Each is
    /// given once, as the corners (of its first face) at its lower and higher vertex. UVs compare as
    /// numbers, and a non-finite coordinate matches only the same bits.
    pub fn seams(&self, uv: &[f32]) -> Vec<[u32; 2]> {
        let at = |c: u32| {
            let c = c as usize * 2;
            (uv[c], uv[c + 1])
        };
        let same = |x: f32, y: f32| x == y || x.to_bits() == y.to_bits();
        let agree = |p: u32, q: u32| {
            let (a, b) = (at(p), at(q));
            same(a.0, b.0) && same(a.1, b.1)
        };
        let mut out = Vec::new();
        let mut i = 0;
        while i < self.sides.len() {
            let first = self.sides[i];
            let mut j = i + 1;
            let mut seam = false;
            while j < self.sides.len() && self.sides[j][..2] == first[..2] {
                let s = self.sides[j];
                seam |= !(agree(first[2], s[2]) && agree(first[3], s[3]));
                j += 1;
            }
            if seam {
                out.push([first[2], first[3]]);
            }
            i = j;
        }
        out
    }
}

/// `sides` ordered by their vertex `at` (0 or 1, below `n`), stably (a counting sort: linear, and small
/// code where the view's module size counts).
fn by_vertex(sides: &[[u32; 4]], at: usize, n: usize) -> Vec<[u32; 4]> {
    let mut next = vec![0usize; n + 1];
    for s in sides {
        next[s[at] as usize + 1] += 1;
    }
    for i in 0..n {
        next[i + 1] += next[i];
    }
    let mut out = vec![[0; 4]; sides.len()];
    for s in sides {
        let slot = &mut next[s[at] as usize];
        out[*slot] = *s;
        *slot += 1;
    }
    out
}

/// The checker texture, RGBA8, from `size`² down to 1², each level a 2×2 box filter of the one above:
/// 8×8 big cells in two tones, each split 2×2, tinted along u (red) and t (blue) so orientation shows.
/// `size` is rounded up to a power of two.
pub fn checker_mips(size: u32) -> Vec<(u32, Vec<u8>)> {
    let size = size.max(1).next_power_of_two();
    let mut level = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let (cx, cy) = (x * 8 / size, y * 8 / size);
            let (fx, fy) = (x * 16 / size, y * 16 / size);
            let big = (cx + cy) % 2 == 0;
            let small = (fx + fy) % 2 == 0;
            let v: f32 = match (big, small) {
                (true, true) => 235.0,
                (true, false) => 205.0,
                (false, true) => 70.0,
                (false, false) => 95.0,
            };
            let tint = |t: u32| (v + t as f32 / size as f32 * 40.0).min(255.0) as u8;
            level.extend_from_slice(&[tint(x), v as u8, tint(y), 255]);
        }
    }
    let mut mips = Vec::new();
    let mut top = (size, level);
    while top.0 > 1 {
        let (s, above) = (top.0 as usize, &top.1);
        let h = s / 2;
        let mut next = vec![0u8; h * h * 4];
        for y in 0..h {
            for x in 0..h {
                for k in 0..4 {
                    let at = |yy: usize, xx: usize| above[(yy * s + xx) * 4 + k] as u32;
                    let sum = at(2 * y, 2 * x)
                        + at(2 * y, 2 * x + 1)
                        + at(2 * y + 1, 2 * x)
                        + at(2 * y + 1, 2 * x + 1);
                    next[(y * h + x) * 4 + k] = ((sum + 2) / 4) as u8;
                }
            }
        }
        mips.push(std::mem::replace(&mut top, (h as u32, next)));
    }
    mips.push(top);
    mips
}

#[cfg(test)]
mod tests {
    use super::*;

    fn floats(bytes: &[u8]) -> Vec<f32> {
        bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect()
    }

    #[test]
    fn fit_frames_the_box_and_the_centre_projects_to_the_middle() {
        let mut o = Orbit::default();
        o.fit(&[0.0, 0.0, 0.0, 2.0, 4.0, 4.0, f32::NAN, 1e30, 0.0]);
        assert_eq!(o.center, Vec3::new(1.0, 2.0, 2.0));
        assert!((o.radius - 3.0).abs() < 1e-6);
        let p = o.view_proj(1.5).project_point3(o.center);
        assert!(
            p.x.abs() < 1e-5 && p.y.abs() < 1e-5 && p.z > 0.0 && p.z < 1.0,
            "{p}"
        );
        // every corner of the box is in front of the camera and inside the depth range
        for c in [
            [0.0, 0.0, 0.0],
            [2.0, 4.0, 4.0],
            [2.0, 0.0, 4.0],
            [0.0, 4.0, 0.0],
        ] {
            let q = o.view_proj(1.0).project_point3(Vec3::from(c));
            assert!(
                q.z > 0.0 && q.z < 1.0 && q.x.abs() <= 1.0 && q.y.abs() <= 1.0,
                "{c:?} -> {q}"
            );
        }
    }

    #[test]
    fn fit_survives_empty_and_flat_input() {
        let mut o = Orbit::default();
        o.fit(&[]);
        assert!(o.radius > 0.0 && o.center.is_finite());
        o.fit(&[1.0, 1.0, 1.0, 1.0, 1.0, 1.0]);
        assert_eq!(o.center, Vec3::ONE);
        assert!(o.radius > 0.0 && o.view_proj(1.0).is_finite());
    }

    #[test]
    fn rotate_and_zoom_stay_in_their_ranges() {
        let mut o = Orbit::default();
        o.rotate(0.0, 1e6);
        assert_eq!(o.pitch, Orbit::MAX_PITCH);
        o.rotate(100.0, -1e6);
        assert_eq!(o.pitch, -Orbit::MAX_PITCH);
        assert!((o.yaw - (0.7 - 1.0)).abs() < 1e-6);
        o.zoom(1e9);
        assert_eq!(o.dist, o.radius * 20.0);
        o.zoom(-1e9);
        assert_eq!(o.dist, o.radius * 0.3);
        let before = o.clone();
        o.zoom(f32::NAN);
        o.rotate(f32::INFINITY, 0.0);
        assert_eq!(o, before);
        // the eye keeps its distance from the centre
        assert!(((o.eye() - o.center).length() - o.dist).abs() < 1e-5);
    }

    #[test]
    fn vertices_interleave_corners_uvs_and_highlight() {
        let positions = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0];
        let indices = [0, 1, 2, 2, 1, 3];
        let normals: Vec<f32> = (0..6).flat_map(|_| [0.0, 0.0, 1.0]).collect();
        let m = ViewMesh::new(&positions, &indices, &normals).unwrap();
        assert_eq!(m.corners(), 6);
        let uv = [
            0.0,
            0.0,
            1.0,
            0.0,
            0.0,
            1.0,
            0.0,
            1.0,
            1.0,
            0.0,
            f32::NAN,
            1.0,
        ];
        let v = floats(&m.vertices(Some(&uv), Some(&[0, 1])).unwrap());
        assert_eq!(v.len(), 6 * VERTEX_FLOATS);
        let corner = |c: usize| &v[c * VERTEX_FLOATS..(c + 1) * VERTEX_FLOATS];
        // corner 5 is vertex 3, in the second (highlighted) face, with a NaN uv: untextured
        assert_eq!(
            corner(5),
            &[1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0]
        );
        // corner 2 is vertex 2 with uv (0, 1): t = 0 at the top row
        assert_eq!(
            corner(2),
            &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        );
        let plain = floats(&m.vertices(None, None).unwrap());
        assert!(plain
            .chunks_exact(VERTEX_FLOATS)
            .all(|c| c[6..] == [0.0; 4]));
    }

    #[test]
    fn bad_lengths_and_indices_are_errors() {
        let p = [0.0; 9];
        let n = [0.0; 9];
        assert!(ViewMesh::new(&p[..8], &[0, 1, 2], &n)
            .unwrap_err()
            .contains("xyz"));
        assert!(ViewMesh::new(&p, &[0, 1], &n[..6])
            .unwrap_err()
            .contains("triangles"));
        assert!(ViewMesh::new(&p, &[0, 1, 2], &n[..6])
            .unwrap_err()
            .contains("normals"));
        assert!(ViewMesh::new(&p, &[0, 1, 3], &n)
            .unwrap_err()
            .contains("out of range"));
        let m = ViewMesh::new(&p, &[0, 1, 2], &n).unwrap();
        assert!(m
            .vertices(Some(&[0.0; 4]), None)
            .unwrap_err()
            .contains("uv"));
        assert!(m
            .vertices(None, Some(&[1, 1]))
            .unwrap_err()
            .contains("highlight"));
    }

    /// Corner UVs of `per_vertex` (u, v per vertex) through `indices`.
    fn corner_uv(indices: &[u32], per_vertex: impl Fn(usize, u32) -> [f32; 2]) -> Vec<f32> {
        indices
            .iter()
            .enumerate()
            .flat_map(|(c, &v)| per_vertex(c / 3, v))
            .collect()
    }

    #[test]
    fn two_quads_cut_apart_have_one_seam() {
        // vertices 0 1 2 on the bottom row, 3 4 5 on the top; quad A = 0 1 4 3, quad B = 1 2 5 4
        let indices = [0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4];
        let edges = SharedEdges::new(&indices);
        let grid = |v: u32| [(v % 3) as f32, (v / 3) as f32];
        // one island: every shared edge agrees, the boundary is no seam
        assert!(edges.seams(&corner_uv(&indices, |_, v| grid(v))).is_empty());
        // quad B moved right by 2 in UV: the edge 1-4 between the quads is the only seam
        let split = corner_uv(&indices, |f, v| {
            let [u, w] = grid(v);
            [if f >= 2 { u + 2.0 } else { u }, w]
        });
        let seams = edges.seams(&split);
        assert_eq!(seams.len(), 1, "{seams:?}");
        let ends: Vec<u32> = seams[0].iter().map(|&c| indices[c as usize]).collect();
        assert_eq!(ends, [1, 4]);
        // a difference at one end is enough; matching NaNs are no seam
        let mut one_end = corner_uv(&indices, |_, v| grid(v));
        one_end[2 * 6 + 1] = 0.5; // face 2's corner at vertex 1
        assert_eq!(edges.seams(&one_end).len(), 1);
        let nan = corner_uv(
            &indices,
            |_, v| if v == 4 { [f32::NAN; 2] } else { grid(v) },
        );
        assert!(edges.seams(&nan).is_empty());
    }

    #[test]
    fn a_cube_with_one_island_per_side_has_twelve_seams() {
        // vertex v at (v & 1, v >> 1 & 1, v >> 2 & 1); two triangles per side
        let sides: [[u32; 4]; 6] = [
            [0, 1, 3, 2],
            [4, 6, 7, 5],
            [0, 4, 5, 1],
            [2, 3, 7, 6],
            [0, 2, 6, 4],
            [1, 5, 7, 3],
        ];
        let indices: Vec<u32> = sides
            .iter()
            .flat_map(|q| [q[0], q[1], q[2], q[0], q[2], q[3]])
            .collect();
        let positions: Vec<f32> = (0..8u32)
            .flat_map(|v| [(v & 1) as f32, (v >> 1 & 1) as f32, (v >> 2 & 1) as f32])
            .collect();
        let normals = vec![0.0; indices.len() * 3];
        let mesh = ViewMesh::new(&positions, &indices, &normals).unwrap();
        // each side its own unit square, side k at u = 2k
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let uv: Vec<f32> = (0..6)
            .flat_map(|k| {
                let at = |i: usize| [square[i][0] + 2.0 * k as f32, square[i][1]];
                [at(0), at(1), at(2), at(0), at(2), at(3)]
            })
            .flatten()
            .collect();
        let seams = floats(&mesh.seams(&uv).unwrap());
        assert_eq!(seams.len(), 12 * SEAM_FLOATS);
        // every segment is one of the cube's edges: unit length along one axis, never a side's diagonal
        for s in seams.chunks_exact(SEAM_FLOATS) {
            let d: f32 = (0..3).map(|k| (s[k] - s[k + 3]).abs()).sum();
            assert_eq!(d, 1.0, "{s:?}");
        }
        // one island wrapped around the whole cube has no seam at all: every vertex keeps one UV
        let welded: Vec<f32> = indices.iter().flat_map(|&v| [v as f32, 0.0]).collect();
        assert!(mesh.seams(&welded).unwrap().is_empty());
        assert!(mesh.seams(&uv[2..]).unwrap_err().contains("uv"));
    }

    #[test]
    fn checker_has_a_full_mip_chain_that_averages() {
        let mips = checker_mips(CHECKER_SIZE);
        assert_eq!(mips.len(), 10);
        for (i, (s, px)) in mips.iter().enumerate() {
            assert_eq!(*s, CHECKER_SIZE >> i);
            assert_eq!(px.len(), (s * s * 4) as usize);
        }
        // two tones at the top, their mean at the bottom; alpha stays opaque
        let top = &mips[0].1;
        assert_eq!(top[1], 235);
        assert_eq!(top[(64 * 4) + 1], 70, "the next big cell is dark");
        let last = &mips[9].1;
        assert!(last[1] > 110 && last[1] < 190, "{last:?}");
        assert_eq!(last[3], 255);
        assert_eq!(checker_mips(3)[0].0, 4);
    }
}
