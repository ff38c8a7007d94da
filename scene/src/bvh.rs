//! A bounding-volume hierarchy over triangles: binned surface-area-heuristic
//! splits (median split where the bins cannot tell centroids apart), leaves
//! of at most 4 triangles, slab tests for boxes and
//! Möller–Trumbore (1997) for triangles. Traversal visits the nearer child
//! first and keeps an explicit stack (no recursion) of nodes with their
//! entry distances, so a popped node costs one compare, not a slab test.
//! The triangles are stored in leaf order with their edges precomputed:
//! the same arithmetic as testing from the vertices, so the same hits.

use super::{Bounds, Mesh};
use geometry::camera::Ray;
use glam::Vec3;

const LEAF_SIZE: usize = 4;

#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Bounds,
    /// Leaf: first triangle in `order`; interior: index of the right child
    /// (the left child is the next node).
    start_or_right: u32,
    /// Leaf: triangle count; interior: 0.
    count: u32,
}

/// A ray–surface intersection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub t: f32,
    pub triangle: u32,
    /// Barycentric weights of vertices 1 and 2 (vertex 0 gets 1 − u − v).
    pub u: f32,
    pub v: f32,
}

/// A triangle as Möller–Trumbore reads it: a vertex and the two edges from it.
#[derive(Clone, Copy, Debug)]
struct Tri {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
}

impl Tri {
    fn new(t: &[Vec3; 3]) -> Tri {
        Tri { v0: t[0], e1: t[1] - t[0], e2: t[2] - t[0] }
    }
}

/// The BVH of one mesh (triangles copied in leaf order, for locality).
pub struct Bvh {
    nodes: Vec<Node>,
    /// Each stored triangle's index in the mesh.
    ids: Vec<u32>,
    tris: Vec<Tri>,
}

impl Bvh {
    /// Builds the hierarchy.
    pub fn build(mesh: &Mesh) -> Bvh {
        let tris: Vec<[Vec3; 3]> =
            mesh.triangles.iter().map(|t| [0, 1, 2].map(|k| mesh.positions[t[k] as usize])).collect();
        let centroids: Vec<Vec3> = tris.iter().map(|t| (t[0] + t[1] + t[2]) / 3.0).collect();
        let mut order: Vec<u32> = (0..tris.len() as u32).collect();
        let nodes = Vec::with_capacity(2 * tris.len() / LEAF_SIZE + 1);
        let mut b = Build { tris: &tris, centroids: &centroids, nodes };
        build_node(&mut b, &mut order, 0, 0);
        let nodes = b.nodes;
        let tris = order.iter().map(|&i| Tri::new(&tris[i as usize])).collect();
        Bvh { nodes, ids: order, tris }
    }

    /// Number of nodes (for tests and stats).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// The nearest hit with `t` in `(t_min, t_max)`.
    pub fn intersect(&self, ray: &Ray, t_min: f32, t_max: f32) -> Option<Hit> {
        self.traverse(ray, t_min, t_max, false)
    }

    /// True when anything blocks the ray in `(t_min, t_max)` (shadow rays:
    /// any hit ends the search).
    pub fn occluded(&self, ray: &Ray, t_min: f32, t_max: f32) -> bool {
        self.traverse(ray, t_min, t_max, true).is_some()
    }

    fn traverse(&self, ray: &Ray, t_min: f32, mut t_max: f32, any: bool) -> Option<Hit> {
        let inv = ray.dir.recip();
        let root = self.nodes.first()?;
        let mut best = None;
        // (node, the ray's entry distance into its box when it was pushed).
        let mut stack = [(0u32, 0.0f32); 64];
        stack[0].1 = slab(&root.bounds, ray.origin, inv, t_min, t_max)?;
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let (index, near) = stack[sp];
            // The box was entered within the old t_max; it still is iff `near`
            // is within the new one (the slab test's answer, with its slack).
            if near > t_max * (1.0 + SLAB_SLACK) {
                continue;
            }
            let node = &self.nodes[index as usize];
            if node.count > 0 {
                let s = node.start_or_right as usize;
                for k in s..s + node.count as usize {
                    let Some((t, u, v)) = triangle_hit(&self.tris[k], ray, t_min, t_max) else { continue };
                    let id = self.ids[k];
                    // An equal distance goes to the lower triangle id, so the hit
                    // does not depend on the order the tree visits triangles in.
                    if t < t_max || best.is_some_and(|b: Hit| id < b.triangle) {
                        t_max = t;
                        best = Some(Hit { t, triangle: id, u, v });
                        if any {
                            return best;
                        }
                    }
                }
            } else {
                let (left, right) = (index + 1, node.start_or_right);
                let dl = slab(&self.nodes[left as usize].bounds, ray.origin, inv, t_min, t_max);
                let dr = slab(&self.nodes[right as usize].bounds, ray.origin, inv, t_min, t_max);
                // Push the farther child first so the nearer one is visited first.
                let (first, second) = match (dl, dr) {
                    (Some(a), Some(b)) if b < a => ((right, b), Some((left, a))),
                    (Some(a), Some(b)) => ((left, a), Some((right, b))),
                    (Some(a), None) => ((left, a), None),
                    (None, Some(b)) => ((right, b), None),
                    (None, None) => continue,
                };
                if let Some(s) = second {
                    stack[sp] = s;
                    sp += 1;
                }
                stack[sp] = first;
                sp += 1;
            }
        }
        best
    }
}

/// Bins per axis of the surface-area heuristic's split search.
const SAH_BINS: usize = 16;

/// Below this depth the tree splits at the median: an SAH tree can be
/// lopsided, and the median keeps any tree within the traversal's stack
/// (32 + log2 of the triangle count < 64).
const SAH_DEPTH: usize = 32;

struct Build<'a> {
    tris: &'a [[Vec3; 3]],
    centroids: &'a [Vec3],
    nodes: Vec<Node>,
}

fn build_node(b: &mut Build, order: &mut [u32], start: usize, depth: usize) -> u32 {
    let (tris, centroids) = (b.tris, b.centroids);
    let mut bounds = Bounds::EMPTY;
    let mut cb = Bounds::EMPTY;
    for &i in order.iter() {
        tris[i as usize].iter().for_each(|&p| bounds.grow(p));
        cb.grow(centroids[i as usize]);
    }
    let index = b.nodes.len() as u32;
    b.nodes.push(Node { bounds, start_or_right: start as u32, count: order.len() as u32 });
    if order.len() <= LEAF_SIZE || cb.extent().max_element() <= 0.0 {
        return index;
    }
    let sah = if depth < SAH_DEPTH { sah_split(tris, centroids, order, &cb) } else { None };
    let mid = match sah {
        Some((axis, bin)) => {
            // A stable partition: the same tree from the same mesh, always.
            let (lo, hi): (Vec<u32>, Vec<u32>) =
                order.iter().partition(|&&i| bin_of(centroids[i as usize], &cb, axis) < bin);
            order[..lo.len()].copy_from_slice(&lo);
            order[lo.len()..].copy_from_slice(&hi);
            lo.len()
        }
        None => median_split(centroids, order, &cb),
    };
    let (lo, hi) = order.split_at_mut(mid);
    build_node(b, lo, start, depth + 1);
    let right = build_node(b, hi, start + mid, depth + 1);
    b.nodes[index as usize].start_or_right = right;
    b.nodes[index as usize].count = 0;
    index
}

/// The binned surface-area heuristic (Wald 2007, "On fast construction of
/// SAH-based bounding volume hierarchies"): over [`SAH_BINS`] centroid bins
/// on each axis, the split `(axis, first bin of the right side)` that
/// minimises area(left)·count(left) + area(right)·count(right), the expected
/// cost of a random ray through the node. `None` when every centroid falls
/// in one bin on every axis.
fn sah_split(tris: &[[Vec3; 3]], centroids: &[Vec3], order: &[u32], cb: &Bounds) -> Option<(usize, usize)> {
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        if cb.extent()[axis] <= 0.0 {
            continue;
        }
        let mut boxes = [Bounds::EMPTY; SAH_BINS];
        let mut counts = [0usize; SAH_BINS];
        for &i in order {
            let b = bin_of(centroids[i as usize], cb, axis);
            counts[b] += 1;
            tris[i as usize].iter().for_each(|&p| boxes[b].grow(p));
        }
        // Right-side areas and counts for each split, swept from the top.
        let mut right_cost = [0.0f32; SAH_BINS];
        let (mut acc, mut n) = (Bounds::EMPTY, 0);
        for bin in (1..SAH_BINS).rev() {
            acc = Bounds::union(acc, boxes[bin]);
            n += counts[bin];
            right_cost[bin] = if n > 0 { half_area(&acc) * n as f32 } else { f32::INFINITY };
        }
        let (mut acc, mut n) = (Bounds::EMPTY, 0);
        for bin in 1..SAH_BINS {
            acc = Bounds::union(acc, boxes[bin - 1]);
            n += counts[bin - 1];
            if n == 0 || n == order.len() {
                continue;
            }
            let cost = half_area(&acc) * n as f32 + right_cost[bin];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, bin));
            }
        }
    }
    best.map(|(_, axis, bin)| (axis, bin))
}

/// The bin of a centroid along `axis` of the centroid bounds `cb`.
fn bin_of(c: Vec3, cb: &Bounds, axis: usize) -> usize {
    let scale = SAH_BINS as f32 / cb.extent()[axis];
    (((c[axis] - cb.min[axis]) * scale) as usize).min(SAH_BINS - 1)
}

/// Half a box's surface area (the SAH compares areas, so the factor 2 is moot).
fn half_area(b: &Bounds) -> f32 {
    let e = b.extent();
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// The median split on the widest centroid axis: the fallback when the bins
/// cannot tell centroids apart. Returns the left side's length.
fn median_split(centroids: &[Vec3], order: &mut [u32], cb: &Bounds) -> usize {
    let ext = cb.extent();
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]));
    mid
}

/// The relative slack of box tests. A box's entry distance and a triangle's
/// hit distance are both rounded: a ray that meets a triangle at a vertex or
/// edge on its box's face can find the box entered a few ulps after the hit,
/// or after it leaves, and skip the nearest triangle. Boxes are therefore
/// entered up to this fraction beyond `t_max` and their exit (PBRT's
/// conservative slab test, §3.9.2, with room for the triangle's rounding too):
/// a few extra boxes visited, never a hit missed.
const SLAB_SLACK: f32 = 1e-5;

/// Entry distance of the ray into the box, if it enters within (t_min, t_max)
/// (up to [`SLAB_SLACK`]).
#[inline]
fn slab(b: &Bounds, o: Vec3, inv: Vec3, t_min: f32, t_max: f32) -> Option<f32> {
    let t0 = (b.min - o) * inv;
    let t1 = (b.max - o) * inv;
    let near = t0.min(t1).max_element().max(t_min);
    let far = t0.max(t1).min_element().min(t_max);
    (near <= far * (1.0 + SLAB_SLACK)).then_some(near)
}

/// Möller–Trumbore: (t, u, v) of the hit, if within (t_min, t_max].
#[inline]
fn triangle_hit(tri: &Tri, ray: &Ray, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
    let (e1, e2) = (tri.e1, tri.e2);
    let p = ray.dir.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = ray.origin - tri.v0;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = ray.dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = e2.dot(q) * inv;
    (t > t_min && t <= t_max).then_some((t, u, v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedural::box_mesh;

    /// The BVH finds exactly what brute force over all triangles finds.
    #[test]
    fn bvh_agrees_with_brute_force() {
        let mut mesh = box_mesh(Vec3::new(-0.5, -0.2, -0.3), Vec3::new(0.4, 0.3, 0.6), 0);
        for k in 1..20 {
            let off = Vec3::new(k as f32 * 0.07 - 0.7, (k % 3) as f32 * 0.2 - 0.2, (k % 5) as f32 * 0.1);
            mesh.append(box_mesh(off, off + Vec3::splat(0.1), 0));
        }
        let bvh = Bvh::build(&mesh);
        assert!(bvh.node_count() > 10);
        let tris: Vec<[Vec3; 3]> =
            mesh.triangles.iter().map(|t| [0, 1, 2].map(|k| mesh.positions[t[k] as usize])).collect();
        let mut hits = 0;
        for i in 0..400 {
            let a = i as f32 * 0.137;
            let origin = Vec3::new(3.0 * a.sin(), 0.7 * (a * 0.3).cos(), 3.0 * a.cos());
            let target = Vec3::new(0.3 * (a * 1.7).sin(), 0.2 * (a * 2.3).cos(), 0.2 * (a * 0.9).sin());
            let ray = Ray { origin, dir: (target - origin).normalize() };
            let brute = tris
                .iter()
                .enumerate()
                .filter_map(|(k, t)| triangle_hit(&Tri::new(t), &ray, 1e-4, f32::INFINITY).map(|h| (h.0, k)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let fast = bvh.intersect(&ray, 1e-4, f32::INFINITY);
            match (brute, fast) {
                (None, None) => {}
                (Some((t, _)), Some(h)) => {
                    hits += 1;
                    assert!((t - h.t).abs() < 1e-5);
                    assert!(bvh.occluded(&ray, 1e-4, f32::INFINITY));
                    assert!(!bvh.occluded(&ray, 1e-4, t * 0.999));
                }
                other => panic!("ray {i}: brute force and BVH disagree: {other:?}"),
            }
        }
        assert!(hits > 100, "only {hits} rays hit: the test would prove little");
    }

    /// On a procedural car, whose panels share many edges, the BVH's nearest
    /// hit is exactly brute force's under the same rule (the nearest, an
    /// equal distance to the lower triangle id): the hit does not depend on
    /// the tree. Rays are aimed at vertices and edge midpoints, where ties are.
    #[test]
    fn the_nearest_hit_on_a_car_is_brute_forces_tie_for_tie() {
        for index in 0..7 {
            nearest_hits_match_brute_force(&crate::procedural::car(0, index).1);
        }
    }

    fn nearest_hits_match_brute_force(mesh: &Mesh) {
        let bvh = Bvh::build(mesh);
        let tris: Vec<Tri> =
            mesh.triangles.iter().map(|t| Tri::new(&[0, 1, 2].map(|k| mesh.positions[t[k] as usize]))).collect();
        let mut targets: Vec<Vec3> = mesh.positions.clone();
        targets.extend(
            mesh.triangles.iter().map(|t| 0.5 * (mesh.positions[t[0] as usize] + mesh.positions[t[1] as usize])),
        );
        let mut hits = 0;
        for (i, &target) in targets.iter().enumerate().step_by(3) {
            let a = i as f32 * 0.61;
            let origin = Vec3::new(3.0 * a.sin(), 0.3 + 0.8 * (a * 0.7).cos(), 3.0 * a.cos());
            let ray = Ray { origin, dir: (target - origin).normalize() };
            let mut brute: Option<Hit> = None;
            for (k, tri) in tris.iter().enumerate() {
                if let Some((t, u, v)) = triangle_hit(tri, &ray, 1e-4, f32::INFINITY) {
                    if brute.is_none_or(|b| t < b.t || (t == b.t && (k as u32) < b.triangle)) {
                        brute = Some(Hit { t, triangle: k as u32, u, v });
                    }
                }
            }
            let fast = bvh.intersect(&ray, 1e-4, f32::INFINITY);
            assert_eq!(fast, brute, "{}: ray {i} towards {target}", mesh.name);
            hits += brute.is_some() as usize;
        }
        assert!(hits > targets.len() / 6, "only {hits} rays hit: the test would prove little");
    }

    /// Hard case: rays through the shared edge (and the shared vertex) of two
    /// triangles that tile a square hit it — no crack between them — and a
    /// degenerate triangle (three equal vertices, or three on a line) is
    /// never hit and never gives a NaN.
    #[test]
    fn grazing_a_shared_edge_hits_and_degenerate_triangles_never_do() {
        let tri = |a: Vec3, b: Vec3, c: Vec3| [a, b, c];
        let (p0, p1, p2, p3) = (
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(1.0, -1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(-1.0, 1.0, 0.0),
        );
        let square = [tri(p0, p1, p2), tri(p0, p2, p3)];
        for k in 0..=20 {
            // Points on the diagonal p0–p2, the edge both triangles share (k = 0, 20: its vertices).
            let s = -1.0 + 0.1 * k as f32;
            let ray = Ray { origin: Vec3::new(s, s, 2.0), dir: Vec3::new(0.0, 0.0, -1.0) };
            let hits: Vec<f32> = square
                .iter()
                .filter_map(|t| triangle_hit(&Tri::new(t), &ray, 1e-4, f32::INFINITY))
                .map(|h| h.0)
                .collect();
            assert!(!hits.is_empty(), "a crack along the shared edge at s = {s}");
            assert!(hits.iter().all(|&t| (t - 2.0).abs() < 1e-6), "{hits:?}");
        }
        let a = Vec3::new(0.3, 0.2, 0.0);
        for degenerate in [tri(a, a, a), tri(p0, Vec3::ZERO, p2)] {
            for dir in
                [Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.3, 0.3, -1.0).normalize(), Vec3::new(1.0, 1.0, 0.0).normalize()]
            {
                let ray = Ray { origin: Vec3::new(0.0, 0.0, 2.0) - 2.0 * dir, dir };
                assert_eq!(triangle_hit(&Tri::new(&degenerate), &ray, 1e-4, f32::INFINITY), None);
            }
        }
    }
}
