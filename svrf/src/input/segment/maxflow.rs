//! Maximum flow / minimum cut by Dinic's algorithm (level graph by BFS,
//! blocking flow by an iterative DFS, so no recursion however long a path
//! is). Arcs come in pairs `e`, `e ^ 1`: an arc and its reverse.

use std::collections::VecDeque;

/// A flow network with `f32` capacities.
pub struct Graph {
    head: Vec<u32>,
    next: Vec<u32>,
    to: Vec<u32>,
    cap: Vec<f32>,
}

const NONE: u32 = u32::MAX;

impl Graph {
    pub fn new(nodes: usize) -> Graph {
        Graph { head: vec![NONE; nodes], next: Vec::new(), to: Vec::new(), cap: Vec::new() }
    }

    /// Adds `u → v` with capacity `forward` and `v → u` with `backward`.
    pub fn add_edge(&mut self, u: usize, v: usize, forward: f32, backward: f32) {
        for (a, b, c) in [(u, v, forward), (v, u, backward)] {
            self.next.push(self.head[a]);
            self.to.push(b as u32);
            self.cap.push(c.max(0.0));
            self.head[a] = (self.to.len() - 1) as u32;
        }
    }

    /// Levels from `s` over arcs with residual capacity (−1: unreached).
    fn levels(&self, s: usize) -> Vec<i32> {
        let mut level = vec![-1; self.head.len()];
        level[s] = 0;
        let mut queue = VecDeque::from([s]);
        while let Some(u) = queue.pop_front() {
            let mut e = self.head[u];
            while e != NONE {
                let v = self.to[e as usize] as usize;
                if self.cap[e as usize] > 0.0 && level[v] < 0 {
                    level[v] = level[u] + 1;
                    queue.push_back(v);
                }
                e = self.next[e as usize];
            }
        }
        level
    }

    /// One blocking flow on the level graph, by repeated DFS from `s`.
    fn blocking_flow(&mut self, s: usize, t: usize, level: &[i32]) -> f64 {
        let mut it: Vec<u32> = self.head.clone();
        let mut total = 0.0f64;
        let mut path: Vec<u32> = Vec::new(); // arcs from s
        let mut u = s;
        loop {
            if u == t {
                let push = path.iter().map(|&e| self.cap[e as usize]).fold(f32::INFINITY, f32::min);
                for &e in &path {
                    self.cap[e as usize] -= push;
                    self.cap[(e ^ 1) as usize] += push;
                }
                total += push as f64;
                // Back up to the tail of the first saturated arc.
                let k = path.iter().position(|&e| self.cap[e as usize] <= 0.0).unwrap_or(0);
                path.truncate(k);
                u = path.last().map_or(s, |&e| self.to[e as usize] as usize);
                continue;
            }
            // Advance along an admissible arc.
            let mut advanced = false;
            while it[u] != NONE {
                let e = it[u] as usize;
                let v = self.to[e] as usize;
                if self.cap[e] > 0.0 && level[v] == level[u] + 1 {
                    path.push(e as u32);
                    u = v;
                    advanced = true;
                    break;
                }
                it[u] = self.next[e];
            }
            if advanced {
                continue;
            }
            // Dead end: retreat and skip the arc that led here.
            let Some(e) = path.pop() else { return total };
            let tail = self.to[(e ^ 1) as usize] as usize;
            it[tail] = self.next[it[tail] as usize];
            u = tail;
        }
    }

    /// The maximum flow from `s` to `t`; the network keeps the residual.
    pub fn max_flow(&mut self, s: usize, t: usize) -> f64 {
        let mut flow = 0.0;
        loop {
            let level = self.levels(s);
            if level[t] < 0 {
                return flow;
            }
            flow += self.blocking_flow(s, t, &level);
        }
    }

    /// After [`Graph::max_flow`]: the nodes on the source's side of the minimum cut.
    pub fn source_side(&self, s: usize) -> Vec<bool> {
        self.levels(s).into_iter().map(|l| l >= 0).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// CLRS's example network: maximum flow 23.
    #[test]
    fn the_textbook_network_has_flow_23_and_its_cut() {
        let mut g = Graph::new(6);
        for (u, v, c) in [
            (0, 1, 16.0),
            (0, 2, 13.0),
            (1, 3, 12.0),
            (2, 1, 4.0),
            (2, 4, 14.0),
            (3, 2, 9.0),
            (3, 5, 20.0),
            (4, 3, 7.0),
            (4, 5, 4.0),
        ] {
            g.add_edge(u, v, c, 0.0);
        }
        assert!((g.max_flow(0, 5) - 23.0).abs() < 1e-6);
        assert_eq!(g.source_side(0), vec![true, true, true, false, true, false]);
    }

    /// A long chain (deep DFS): the flow is its weakest link.
    #[test]
    fn a_long_chain_needs_no_recursion() {
        let n = 100_000;
        let mut g = Graph::new(n);
        for k in 0..n - 1 {
            g.add_edge(k, k + 1, if k == n / 2 { 0.5 } else { 3.0 }, 0.0);
        }
        assert!((g.max_flow(0, n - 1) - 0.5).abs() < 1e-6);
    }
}
