//! The topology of a triangle mesh, built once per level and checked: each
//! directed edge's face, each face's neighbours, and each vertex's one-ring
//! in the order of the faces' winding.
//!
//! What a subdivision scheme cannot take is an error naming the offending
//! element, never a panic or a silent wrong surface: an index out of range,
//! a face that repeats a vertex, an edge shared by more than two faces (or by
//! two faces that traverse it the same way, which is inconsistent
//! orientation), a vertex whose faces form more than one fan (a "bowtie").
//! A vertex no face uses has no ring ([`Ring::Unused`]); callers decide what
//! to do with it.

use std::collections::HashMap;

/// A face's neighbour across an edge, or none (a boundary edge).
pub const NONE: u32 = u32::MAX;

/// A mesh's topology that a scheme cannot take.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TopologyError {
    /// A vertex index outside the vertex list.
    IndexOutOfRange {
        /// The face.
        face: usize,
        /// The index.
        index: i64,
        /// The vertex count.
        vertices: usize,
    },
    /// A face that names a vertex twice.
    RepeatedVertex {
        /// The face.
        face: usize,
    },
    /// An edge used by more than two faces.
    NonManifoldEdge {
        /// Its ends.
        edge: (u32, u32),
    },
    /// An edge two faces traverse in the same direction.
    InconsistentOrientation {
        /// Its ends.
        edge: (u32, u32),
        /// The two faces.
        faces: (usize, usize),
    },
    /// A vertex whose faces form more than one fan.
    Bowtie {
        /// The vertex.
        vertex: u32,
    },
}

impl std::fmt::Display for TopologyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TopologyError::IndexOutOfRange {
                face,
                index,
                vertices,
            } => write!(
                f,
                "face {face} has vertex index {index}, out of range for {vertices} vertices"
            ),
            TopologyError::RepeatedVertex { face } => {
                write!(f, "face {face} names a vertex twice")
            }
            TopologyError::NonManifoldEdge { edge } => write!(
                f,
                "the edge between vertices {} and {} is shared by more than two faces",
                edge.0, edge.1
            ),
            TopologyError::InconsistentOrientation { edge, faces } => write!(
                f,
                "faces {} and {} both run from vertex {} to {}: their orientations disagree",
                faces.0, faces.1, edge.0, edge.1
            ),
            TopologyError::Bowtie { vertex } => write!(
                f,
                "vertex {vertex} joins faces that form more than one fan (a non-manifold vertex)"
            ),
        }
    }
}

/// A vertex's neighbours in winding order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ring {
    /// No face uses the vertex.
    Unused,
    /// An interior vertex: its `n` neighbours, each face `(v, ring[i], ring[i+1])`.
    Interior(Vec<u32>),
    /// A boundary vertex: `n + 1` neighbours for its `n` faces, the first and
    /// the last on the boundary, each face `(v, ring[i], ring[i+1])`.
    Boundary(Vec<u32>),
}

/// A triangle mesh's topology.
#[derive(Clone, Debug)]
pub struct Topology {
    /// The faces.
    pub faces: Vec<[u32; 3]>,
    /// `adj[f][k]`: the face across edge `k` of face `f` (from vertex `k` to
    /// vertex `k+1`), or [`NONE`].
    pub adj: Vec<[u32; 3]>,
    /// Each vertex's ring.
    pub rings: Vec<Ring>,
}

impl Topology {
    /// The topology of `faces` over `vertices` vertices, checked.
    pub fn new(faces: Vec<[u32; 3]>, vertices: usize) -> Result<Topology, TopologyError> {
        for (f, t) in faces.iter().enumerate() {
            if let Some(&i) = t.iter().find(|&&i| i as usize >= vertices) {
                return Err(TopologyError::IndexOutOfRange {
                    face: f,
                    index: i as i64,
                    vertices,
                });
            }
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(TopologyError::RepeatedVertex { face: f });
            }
        }
        // each directed edge's face; a second face on the same directed edge
        // is inconsistent orientation (or a third face on the edge)
        let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(3 * faces.len());
        for (f, t) in faces.iter().enumerate() {
            for k in 0..3 {
                let e = (t[k], t[(k + 1) % 3]);
                if let Some(&g) = directed.get(&e) {
                    let other = directed.contains_key(&(e.1, e.0));
                    return Err(if other {
                        TopologyError::NonManifoldEdge {
                            edge: (e.0.min(e.1), e.0.max(e.1)),
                        }
                    } else {
                        TopologyError::InconsistentOrientation {
                            edge: e,
                            faces: (g as usize, f),
                        }
                    });
                }
                directed.insert(e, f as u32);
            }
        }
        let adj: Vec<[u32; 3]> = faces
            .iter()
            .map(|t| {
                std::array::from_fn(|k| {
                    let e = (t[(k + 1) % 3], t[k]);
                    directed.get(&e).copied().unwrap_or(NONE)
                })
            })
            .collect();
        // faces around each vertex
        let mut count = vec![0u32; vertices];
        let mut start = vec![NONE; vertices];
        for (f, t) in faces.iter().enumerate() {
            for &v in t {
                count[v as usize] += 1;
                start[v as usize] = f as u32;
            }
        }
        let mut rings = Vec::with_capacity(vertices);
        for v in 0..vertices as u32 {
            if start[v as usize] == NONE {
                rings.push(Ring::Unused);
                continue;
            }
            let ring = Self::ring(&faces, &adj, v, start[v as usize], count[v as usize])?;
            rings.push(ring);
        }
        Ok(Topology { faces, adj, rings })
    }

    /// Which corner of face `f` vertex `v` is.
    fn corner(faces: &[[u32; 3]], f: u32, v: u32) -> usize {
        let t = faces[f as usize];
        (0..3).find(|&k| t[k] == v).unwrap_or(0)
    }

    /// The ring of `v` from one of its faces: walk back (across the edge
    /// into `v`) to a boundary or all the way round, then forward collecting
    /// neighbours. Fewer faces reached than use `v`: a bowtie.
    fn ring(
        faces: &[[u32; 3]],
        adj: &[[u32; 3]],
        v: u32,
        start: u32,
        uses: u32,
    ) -> Result<Ring, TopologyError> {
        // in face (v, a, b) the face before it around v shares the edge
        // v → a (edge index k), the face after it the edge b → v (k + 2)
        let before = |f: u32| adj[f as usize][Self::corner(faces, f, v)];
        let after = |f: u32| adj[f as usize][(Self::corner(faces, f, v) + 2) % 3];
        let mut first = start;
        let mut boundary = false;
        loop {
            let b = before(first);
            if b == NONE {
                boundary = true;
                break;
            }
            if b == start {
                break;
            }
            first = b;
        }
        let mut ring = Vec::new();
        let mut f = first;
        let mut reached = 0;
        loop {
            let t = faces[f as usize];
            let k = Self::corner(faces, f, v);
            if ring.is_empty() {
                ring.push(t[(k + 1) % 3]);
            }
            ring.push(t[(k + 2) % 3]);
            reached += 1;
            let a = after(f);
            if a == NONE || a == first || reached > uses {
                break;
            }
            f = a;
        }
        if reached != uses {
            return Err(TopologyError::Bowtie { vertex: v });
        }
        if boundary {
            Ok(Ring::Boundary(ring))
        } else {
            // the last neighbour closes the ring on the first
            ring.pop();
            Ok(Ring::Interior(ring))
        }
    }

    /// The undirected edges, each once, with the two faces on it (the
    /// second [`NONE`] on a boundary).
    #[must_use]
    pub fn edges(&self) -> Vec<((u32, u32), (u32, u32))> {
        let mut out = Vec::with_capacity(3 * self.faces.len() / 2 + 1);
        for (f, t) in self.faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let g = self.adj[f][k];
                // each interior edge once, from its face of smaller index
                if g == NONE || (f as u32) < g {
                    out.push(((a, b), (f as u32, g)));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rings_follow_the_winding() {
        // a square split into two triangles: every vertex on the boundary
        let t = Topology::new(vec![[0, 1, 2], [0, 2, 3]], 4).unwrap();
        assert_eq!(t.rings[0], Ring::Boundary(vec![1, 2, 3]));
        assert_eq!(t.rings[1], Ring::Boundary(vec![2, 0]));
        assert_eq!(t.rings[2], Ring::Boundary(vec![3, 0, 1]));
        // a closed tetrahedron: valence 3 everywhere, interior
        let tet = Topology::new(vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], 4).unwrap();
        for r in &tet.rings {
            assert!(matches!(r, Ring::Interior(v) if v.len() == 3), "{r:?}");
        }
        assert_eq!(tet.edges().len(), 6);
    }

    #[test]
    fn bad_topology_is_named() {
        let e = |f: Vec<[u32; 3]>, n| Topology::new(f, n).unwrap_err();
        assert_eq!(
            e(vec![[0, 1, 2], [1, 2, 3]], 4),
            TopologyError::InconsistentOrientation {
                edge: (1, 2),
                faces: (0, 1)
            }
        );
        assert_eq!(
            e(vec![[0, 1, 2], [2, 1, 3], [1, 2, 4]], 5),
            TopologyError::NonManifoldEdge { edge: (1, 2) }
        );
        assert_eq!(
            e(vec![[0, 1, 1]], 3),
            TopologyError::RepeatedVertex { face: 0 }
        );
        // two triangles that share only vertex 0
        assert_eq!(
            e(vec![[0, 1, 2], [0, 3, 4]], 5),
            TopologyError::Bowtie { vertex: 0 }
        );
        assert!(matches!(
            e(vec![[0, 1, 7]], 3),
            TopologyError::IndexOutOfRange { index: 7, .. }
        ));
        // an unused vertex is not an error
        let t = Topology::new(vec![[0, 1, 2]], 4).unwrap();
        assert_eq!(t.rings[3], Ring::Unused);
    }
}
