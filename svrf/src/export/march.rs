//! The level set σ = τ of a density grid as a triangle mesh, by marching
//! tetrahedra: each grid cube is split into the six tetrahedra of the
//! Freudenthal triangulation (the paths 0 → e_a → e_a + e_b → (1, 1, 1)),
//! which tile space consistently across cubes, so the surface is closed
//! wherever it does not leave the box. A tetrahedron has only three cases
//! (one corner apart from three, two from two, or none), so there is no
//! 256-entry table and none of marching cubes' ambiguous faces. Vertices sit
//! on grid edges, where σ − τ changes sign, linearly interpolated, and are
//! shared between the triangles of neighbouring cells (one per grid edge).

use super::grid::DensityGrid;
use glam::Vec3;
use std::collections::HashMap;

/// The six tetrahedra of a cube, as corner indices `dx + 2·dy + 4·dz`.
const TETRAHEDRA: [[usize; 4]; 6] =
    [[0, 1, 3, 7], [0, 2, 3, 7], [0, 2, 6, 7], [0, 4, 6, 7], [0, 4, 5, 7], [0, 1, 5, 7]];

/// An indexed triangle mesh, each triangle wound counter-clockwise seen
/// from outside (from lower density).
#[derive(Clone, Debug, Default)]
pub struct Surface {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// Builds the surface one grid edge-vertex at a time.
struct Builder<'a> {
    grid: &'a DensityGrid,
    tau: f32,
    /// Grid edge (lower index, higher index) → vertex.
    vertex_of_edge: HashMap<(usize, usize), u32>,
    out: Surface,
}

impl Builder<'_> {
    fn value(&self, g: usize) -> f32 {
        self.grid.sigma[g] - self.tau
    }

    fn position(&self, g: usize) -> Vec3 {
        let n = self.grid.n;
        DensityGrid::point_of(n, self.grid.bound, g % n, (g / n) % n, g / (n * n))
    }

    /// The vertex on the edge from grid point `a` (inside) to `b` (outside).
    fn vertex(&mut self, a: usize, b: usize) -> u32 {
        let key = (a.min(b), a.max(b));
        if let Some(&v) = self.vertex_of_edge.get(&key) {
            return v;
        }
        let (fa, fb) = (self.value(a), self.value(b));
        let t = (fa / (fa - fb)).clamp(0.0, 1.0);
        let p = self.position(a).lerp(self.position(b), t);
        let v = self.out.positions.len() as u32;
        self.out.positions.push(p);
        self.vertex_of_edge.insert(key, v);
        v
    }

    /// Adds the fan `tris` (one triangle, or a quad's two), all turned to
    /// face `toward_outside` together, so a quad stays consistently wound.
    fn triangles(&mut self, tris: &[[u32; 3]], toward_outside: Vec3) {
        let normal_of = |t: &[u32; 3], out: &Surface| {
            let p = t.map(|v| out.positions[v as usize]);
            (p[1] - p[0]).cross(p[2] - p[0])
        };
        let total: Vec3 = tris.iter().map(|t| normal_of(t, &self.out)).sum();
        let flip = total.dot(toward_outside) < 0.0;
        for t in tris {
            if normal_of(t, &self.out).length_squared() < 1e-20 {
                continue; // zero area: two vertices met at a grid point
            }
            self.out.triangles.push(if flip { [t[0], t[2], t[1]] } else { *t });
        }
    }

    /// One tetrahedron with grid points `g`: inside is σ > τ.
    fn tetrahedron(&mut self, g: [usize; 4]) {
        let (inside, outside): (Vec<usize>, Vec<usize>) = g.iter().partition(|&&v| self.value(v) > 0.0);
        let centre = |s: &[usize], b: &Builder| s.iter().map(|&v| b.position(v)).sum::<Vec3>() / s.len() as f32;
        match (inside.len(), outside.len()) {
            (1, 3) | (3, 1) => {
                let (lone, rest) = if inside.len() == 1 { (inside[0], &outside) } else { (outside[0], &inside) };
                let t = [self.vertex(lone, rest[0]), self.vertex(lone, rest[1]), self.vertex(lone, rest[2])];
                let dir = centre(&outside, self) - centre(&inside, self);
                self.triangles(&[t], dir);
            }
            (2, 2) => {
                let (a, b, c, d) = (inside[0], inside[1], outside[0], outside[1]);
                // The quad a–c, a–d, b–d, b–c, in that cyclic order.
                let q = [self.vertex(a, c), self.vertex(a, d), self.vertex(b, d), self.vertex(b, c)];
                let dir = centre(&outside, self) - centre(&inside, self);
                self.triangles(&[[q[0], q[1], q[2]], [q[0], q[2], q[3]]], dir);
            }
            _ => {}
        }
    }
}

/// The surface σ = τ of `grid` (inside: σ > τ).
pub fn level_set(grid: &DensityGrid, tau: f32) -> Surface {
    let n = grid.n;
    let mut b = Builder { grid, tau, vertex_of_edge: HashMap::new(), out: Surface::default() };
    let index = |i: usize, j: usize, k: usize| (k * n + j) * n + i;
    for k in 0..n - 1 {
        for j in 0..n - 1 {
            for i in 0..n - 1 {
                let corner = |c: usize| index(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                let corners: [usize; 8] = std::array::from_fn(corner);
                let (lo, hi) = corners.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &g| {
                    let v = b.value(g);
                    (lo.min(v), hi.max(v))
                });
                if lo > 0.0 || hi <= 0.0 {
                    continue; // wholly inside or outside: no surface in this cube
                }
                for tet in TETRAHEDRA {
                    b.tetrahedron(tet.map(|c| corners[c]));
                }
            }
        }
    }
    b.out.without_unused_vertices()
}

impl Surface {
    /// Drops the vertices no triangle uses (those of skipped zero-area triangles).
    fn without_unused_vertices(self) -> Surface {
        let mut new_index = vec![u32::MAX; self.positions.len()];
        let mut positions = Vec::with_capacity(self.positions.len());
        let triangles = self
            .triangles
            .iter()
            .map(|t| {
                t.map(|v| {
                    if new_index[v as usize] == u32::MAX {
                        new_index[v as usize] = positions.len() as u32;
                        positions.push(self.positions[v as usize]);
                    }
                    new_index[v as usize]
                })
            })
            .collect();
        Surface { positions, triangles }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_grid(n: usize, radius: f32) -> DensityGrid {
        let bound = 1.0;
        let mut sigma = Vec::new();
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    sigma.push(radius - DensityGrid::point_of(n, bound, i, j, k).length());
                }
            }
        }
        DensityGrid { n, bound, sigma }
    }

    /// Each undirected edge of a closed, consistently wound mesh is used
    /// once in each direction.
    #[test]
    fn a_sphere_is_closed_outward_and_on_the_level_set() {
        let s = level_set(&sphere_grid(24, 0.6), 0.0);
        assert!(s.triangles.len() > 500);
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &s.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
            }
        }
        assert!(
            edges.values().all(|&v| v == 0),
            "an edge not matched by its reverse: not closed or not consistently wound"
        );
        for p in &s.positions {
            assert!((p.length() - 0.6).abs() < 0.02, "vertex {p} off the sphere");
        }
        // Outward: the signed volume (divergence theorem) is positive and near 4/3·π·r³.
        let volume: f32 = s
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| s.positions[v as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        let want = 4.0 / 3.0 * std::f32::consts::PI * 0.6f32.powi(3);
        assert!((volume - want).abs() < 0.03 * want, "volume {volume} vs {want}");
    }

    #[test]
    fn nothing_above_the_threshold_gives_no_surface() {
        assert!(level_set(&sphere_grid(8, 0.6), 5.0).triangles.is_empty());
        assert!(level_set(&sphere_grid(8, 0.6), -5.0).triangles.is_empty());
    }
}
