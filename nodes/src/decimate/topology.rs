//! A mutable triangle soup with vertex→triangle incidence, for local vertex removal.

/// The one-ring of a vertex, ordered counter-clockwise (the triangles' own winding).
#[derive(Clone, Debug)]
pub(super) struct Ring {
    /// Interior: the k neighbours around a closed fan. Boundary: the k + 1 neighbours of an open
    /// fan of k triangles, from the next boundary vertex (`verts[0]`) to the previous one (last).
    pub verts: Vec<u32>,
    /// True when the vertex lies on the mesh boundary.
    pub boundary: bool,
}

#[derive(Clone, Debug)]
pub(super) struct DynMesh {
    pub tris: Vec<[u32; 3]>,
    pub tri_alive: Vec<bool>,
    /// Alive triangles incident on each vertex.
    pub vtris: Vec<Vec<u32>>,
    /// Vertices whose star changed since the last [`DynMesh::take_touched`].
    touched: Vec<u32>,
}

impl DynMesh {
    pub fn new(n_vertices: usize, triangles: &[[u32; 3]]) -> Self {
        let mut vtris = vec![vec![]; n_vertices];
        for (t, tri) in triangles.iter().enumerate() {
            for &v in tri {
                vtris[v as usize].push(t as u32);
            }
        }
        Self { tris: triangles.to_vec(), tri_alive: vec![true; triangles.len()], vtris, touched: vec![] }
    }

    /// The vertices whose star changed since the last call (with repeats).
    pub fn take_touched(&mut self) -> Vec<u32> {
        std::mem::take(&mut self.touched)
    }

    /// Ordered one-ring, or `None` when the star is not a single fan (non-manifold vertex) or empty.
    pub fn ring(&self, v: u32) -> Option<Ring> {
        let star = &self.vtris[v as usize];
        if star.is_empty() {
            return None;
        }
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(star.len());
        for &t in star {
            let tri = self.tris[t as usize];
            let p = tri.iter().position(|&x| x == v)?;
            edges.push((tri[(p + 1) % 3], tri[(p + 2) % 3]));
        }
        for (i, e) in edges.iter().enumerate() {
            if edges[i + 1..].iter().any(|f| f.0 == e.0 || f.1 == e.1) {
                return None;
            }
        }
        let start = edges.iter().find(|e| !edges.iter().any(|f| f.1 == e.0));
        let boundary = start.is_some();
        let first = start.copied().unwrap_or(edges[0]);
        let mut verts = vec![first.0];
        let mut cur = first;
        for _ in 0..edges.len() {
            verts.push(cur.1);
            match edges.iter().find(|e| e.0 == cur.1) {
                Some(n) => cur = *n,
                None => break,
            }
            if !boundary && cur.0 == first.0 {
                break;
            }
        }
        if !boundary {
            // Closed fan: the walk returned to the start vertex, drop the repeat.
            if verts.last() != Some(&first.0) || verts.len() != edges.len() + 1 {
                return None;
            }
            verts.pop();
        } else if verts.len() != edges.len() + 1 {
            return None;
        }
        Some(Ring { verts, boundary })
    }

    /// True when an alive triangle has the edge {a, b}.
    pub fn has_edge(&self, a: u32, b: u32) -> bool {
        self.vtris[a as usize].iter().any(|&t| self.tris[t as usize].contains(&b))
    }

    /// True when an alive triangle has exactly these three vertices (any order).
    pub fn has_triangle(&self, t: [u32; 3]) -> bool {
        self.vtris[t[0] as usize].iter().any(|&i| {
            let s = self.tris[i as usize];
            s.contains(&t[1]) && s.contains(&t[2])
        })
    }

    /// Deletes the star of `v` and adds `new_tris`.
    pub fn replace_star(&mut self, v: u32, new_tris: &[[u32; 3]]) {
        let star = std::mem::take(&mut self.vtris[v as usize]);
        for &t in &star {
            self.tri_alive[t as usize] = false;
            for &w in &self.tris[t as usize] {
                if w != v {
                    self.vtris[w as usize].retain(|&x| x != t);
                }
            }
        }
        for nt in new_tris {
            let id = self.tris.len() as u32;
            self.tris.push(*nt);
            self.tri_alive.push(true);
            for &w in nt {
                self.vtris[w as usize].push(id);
                self.touched.push(w);
            }
        }
    }

    /// Replaces the two alive triangles `t1`, `t2` by `n1`, `n2` (an edge flip).
    pub fn flip(&mut self, t1: usize, t2: usize, n1: [u32; 3], n2: [u32; 3]) {
        for t in [t1, t2] {
            self.tri_alive[t] = false;
            for &w in &self.tris[t] {
                self.vtris[w as usize].retain(|&x| x as usize != t);
            }
        }
        for nt in [n1, n2] {
            let id = self.tris.len() as u32;
            self.tris.push(nt);
            self.tri_alive.push(true);
            for &w in &nt {
                self.vtris[w as usize].push(id);
                self.touched.push(w);
            }
        }
    }

    /// Alive triangles in storage order.
    pub fn alive_triangles(&self) -> impl Iterator<Item = [u32; 3]> + '_ {
        self.tris.iter().zip(&self.tri_alive).filter(|(_, a)| **a).map(|(t, _)| *t)
    }
}
