//! Networks of minima joined by transition states: the lowest path between two
//! minima and the disconnectivity tree (Becker & Karplus, *J. Chem. Phys.* 106,
//! 1495, 1997; Wales, *Energy Landscapes*, 2003). Nodes are minima with their
//! energies; an edge is a transition path between two of them with the energy
//! of its highest point (its saddle).
//!
//! - The **minimax path** between two minima is the path through the network
//!   whose highest saddle is lowest: the barrier a thermally activated system
//!   must cross at the least. Every minimax path can be taken along the
//!   minimum spanning tree of the saddle energies (Kruskal's union of the
//!   lowest edges first), so the path is the tree's path; between two minima
//!   in different components there is none.
//! - The **disconnectivity tree** is the order in which that union joins the
//!   minima: each join merges two sets of minima at the saddle energy that
//!   first connects them (single linkage), the tree a disconnectivity graph
//!   draws.

/// An edge of the network: the transition between minima `a` and `b` whose
/// highest point has energy `top`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Edge {
    pub a: usize,
    pub b: usize,
    pub top: f64,
}

/// One join of the disconnectivity tree: at energy `energy` (the saddle of
/// `edge`), the sets `left` and `right` (a minimum `k < minima`, or the set
/// made by join `j` as `minima + j`) become one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Join {
    pub energy: f64,
    pub left: usize,
    pub right: usize,
    pub edge: usize,
}

/// The minimum spanning forest of `edges` on `minima` nodes by Kruskal's
/// union (lowest `top` first; ties in the order given): the edges it takes,
/// as the disconnectivity tree's joins.
pub fn tree(minima: usize, edges: &[Edge]) -> Vec<Join> {
    let mut order: Vec<usize> = (0..edges.len())
        .filter(|&k| edges[k].a < minima && edges[k].b < minima && edges[k].top.is_finite())
        .collect();
    order.sort_by(|&i, &j| edges[i].top.total_cmp(&edges[j].top));
    // each minimum's set: its root and the tree node standing for the set
    let mut parent: Vec<usize> = (0..minima).collect();
    let mut node: Vec<usize> = (0..minima).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut joins = vec![];
    for k in order {
        let (ra, rb) = (root(&mut parent, edges[k].a), root(&mut parent, edges[k].b));
        if ra == rb {
            continue;
        }
        joins.push(Join {
            energy: edges[k].top,
            left: node[ra],
            right: node[rb],
            edge: k,
        });
        parent[rb] = ra;
        node[ra] = minima + joins.len() - 1;
    }
    joins
}

/// The minimax path from minimum `from` to minimum `to`: the minima along it
/// (both ends included) and the edges between consecutive ones, or `None`
/// where no path joins them. From `from` to itself it is `[from]` and no edge.
pub fn minimax_path(
    minima: usize,
    edges: &[Edge],
    from: usize,
    to: usize,
) -> Option<(Vec<usize>, Vec<usize>)> {
    if from >= minima || to >= minima {
        return None;
    }
    // the spanning forest's adjacency, then a search from `from`
    let mut adjacent: Vec<Vec<(usize, usize)>> = vec![vec![]; minima];
    for j in tree(minima, edges) {
        let e = edges[j.edge];
        adjacent[e.a].push((e.b, j.edge));
        adjacent[e.b].push((e.a, j.edge));
    }
    let mut came: Vec<Option<(usize, usize)>> = vec![None; minima];
    let mut seen = vec![false; minima];
    let mut stack = vec![from];
    seen[from] = true;
    while let Some(i) = stack.pop() {
        for &(j, k) in &adjacent[i] {
            if !seen[j] {
                seen[j] = true;
                came[j] = Some((i, k));
                stack.push(j);
            }
        }
    }
    if !seen[to] {
        return None;
    }
    let (mut nodes, mut used) = (vec![to], vec![]);
    let mut at = to;
    while let Some((prev, k)) = came[at] {
        nodes.push(prev);
        used.push(k);
        at = prev;
    }
    nodes.reverse();
    used.reverse();
    Some((nodes, used))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn edge(a: usize, b: usize, top: f64) -> Edge {
        Edge { a, b, top }
    }

    /// The highest saddle of every simple path from `from` to `to`, by
    /// enumerating them all: the brute-force answer.
    fn lowest_highest(n: usize, edges: &[Edge], from: usize, to: usize) -> Option<f64> {
        fn walk(
            n: usize,
            edges: &[Edge],
            at: usize,
            to: usize,
            seen: &mut Vec<bool>,
            top: f64,
            best: &mut Option<f64>,
        ) {
            if at == to {
                *best = Some(best.map_or(top, |b: f64| b.min(top)));
                return;
            }
            for e in edges {
                let next = if e.a == at {
                    e.b
                } else if e.b == at {
                    e.a
                } else {
                    continue;
                };
                if !seen[next] {
                    seen[next] = true;
                    walk(n, edges, next, to, seen, top.max(e.top), best);
                    seen[next] = false;
                }
            }
        }
        let mut seen = vec![false; n];
        seen[from] = true;
        let mut best = None;
        walk(n, edges, from, to, &mut seen, f64::NEG_INFINITY, &mut best);
        best
    }

    /// Two routes from 0 to 3: a direct edge at 5 and a detour through 1 and 2
    /// whose saddles are 2, 4 and 3: the minimax path is the detour (its
    /// highest saddle 4 < 5), although it has more steps.
    #[test]
    fn the_minimax_path_takes_the_lower_detour() {
        let edges = [
            edge(0, 3, 5.0),
            edge(0, 1, 2.0),
            edge(1, 2, 4.0),
            edge(2, 3, 3.0),
        ];
        let (nodes, used) = minimax_path(4, &edges, 0, 3).expect("a path");
        assert_eq!(nodes, [0, 1, 2, 3]);
        assert_eq!(used, [1, 2, 3]);
        let (back, _) = minimax_path(4, &edges, 3, 0).expect("a path");
        assert_eq!(back, [3, 2, 1, 0]);
        assert_eq!(minimax_path(4, &edges, 2, 2), Some((vec![2], vec![])));
        // disconnected: no path
        assert_eq!(minimax_path(5, &edges, 0, 4), None);
    }

    /// On random networks the tree's path has the brute-force lowest highest
    /// saddle between every pair.
    #[test]
    fn the_minimax_path_agrees_with_brute_force_on_random_networks() {
        let mut seed = 0x9E37_79B9_7F4A_7C15_u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..40 {
            let n = 6;
            let mut edges = vec![];
            for a in 0..n {
                for b in a + 1..n {
                    if next() < 0.5 {
                        edges.push(edge(a, b, 10.0 * next()));
                    }
                }
            }
            for a in 0..n {
                for b in 0..n {
                    let path = minimax_path(n, &edges, a, b);
                    let brute = lowest_highest(n, &edges, a, b);
                    match (path, brute) {
                        (Some((nodes, used)), Some(best)) => {
                            let top = used
                                .iter()
                                .map(|&k| edges[k].top)
                                .fold(f64::NEG_INFINITY, f64::max);
                            assert!(a == b || top == best, "{a} {b}: {top} against {best}");
                            assert_eq!((nodes[0], nodes[nodes.len() - 1]), (a, b));
                        }
                        (None, None) => {}
                        other => panic!("{a} {b}: {other:?}"),
                    }
                }
            }
        }
    }

    /// Three minima in two basins: 0 and 1 join at 2, that pair joins 2 at 6
    /// (the lower of the edges 0-2 at 7 and 1-2 at 6); the tree has one join
    /// fewer than minima, in ascending energy, and its last join spans all.
    #[test]
    fn the_tree_joins_basins_at_their_lowest_saddle() {
        let edges = [edge(0, 1, 2.0), edge(0, 2, 7.0), edge(1, 2, 6.0)];
        let joins = tree(3, &edges);
        assert_eq!(
            joins,
            [
                Join {
                    energy: 2.0,
                    left: 0,
                    right: 1,
                    edge: 0
                },
                Join {
                    energy: 6.0,
                    left: 3,
                    right: 2,
                    edge: 2
                }
            ]
        );
        // a fourth minimum without edges stays apart
        assert_eq!(tree(4, &edges).len(), 2);
    }
}
