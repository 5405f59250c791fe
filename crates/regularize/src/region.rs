//! The region around bad elements: rings, free nodes, boundary tests and
//! independent components.

use crate::fast_hash::{IndexMap as HashMap, IndexSet as HashSet};

use meshmatch_mesh::Mesh;

/// Node-to-element adjacency in compressed rows.
pub(crate) struct Adjacency {
    offsets: Vec<usize>,
    elements: Vec<usize>,
}

impl Adjacency {
    /// Builds the adjacency of every node (elements in increasing order).
    pub(crate) fn new(mesh: &Mesh) -> Self {
        let mut counts = vec![0usize; mesh.n_points() + 1];
        for &n in &mesh.connectivity {
            counts[n + 1] += 1;
        }
        for i in 0..mesh.n_points() {
            counts[i + 1] += counts[i];
        }
        let offsets = counts.clone();
        let mut fill = counts;
        let mut elements = vec![0usize; mesh.connectivity.len()];
        for e in 0..mesh.n_cells() {
            for &n in mesh.cell(e) {
                elements[fill[n]] = e;
                fill[n] += 1;
            }
        }
        Adjacency { offsets, elements }
    }

    /// Elements that use `node`.
    pub(crate) fn of(&self, node: usize) -> &[usize] {
        &self.elements[self.offsets[node]..self.offsets[node + 1]]
    }

    /// Elements that use any of `nodes`, sorted, each once.
    pub(crate) fn around(&self, nodes: &[usize]) -> Vec<usize> {
        let mut elements: Vec<usize> = nodes.iter().flat_map(|&j| self.of(j).iter().copied()).collect();
        elements.sort_unstable();
        elements.dedup();
        elements
    }
}

/// The seeds plus `rings` layers of node-sharing neighbours, sorted; elements
/// for which `exclude` holds (and that are not seeds) are left out and not
/// grown through. Costs what the region holds, not the mesh.
pub(crate) fn grow(
    mesh: &Mesh,
    adj: &Adjacency,
    seeds: &[usize],
    rings: usize,
    exclude: impl Fn(usize) -> bool,
) -> Vec<usize> {
    let mut mark: HashSet<usize> = HashSet::with_capacity_and_hasher(seeds.len() * 8, Default::default());
    let mut out: Vec<usize> = Vec::new();
    for &e in seeds {
        if mark.insert(e) {
            out.push(e);
        }
    }
    let mut front = out.clone();
    for _ in 0..rings {
        let mut next = Vec::new();
        for &e in &front {
            for &n in mesh.cell(e) {
                for &f in adj.of(n) {
                    if mark.insert(f) && !exclude(f) {
                        next.push(f);
                    }
                }
            }
        }
        out.extend_from_slice(&next);
        front = next;
    }
    out.sort_unstable();
    out
}

/// Groups elements into clusters connected through shared nodes (each
/// cluster sorted, clusters in order of their smallest element).
pub(crate) fn clusters(mesh: &Mesh, adj: &Adjacency, elements: &[usize]) -> Vec<Vec<usize>> {
    let mut sorted = elements.to_vec();
    sorted.sort_unstable();
    sorted.dedup();
    let member: HashSet<usize> = sorted.iter().copied().collect();
    let mut seen: HashSet<usize> = HashSet::with_capacity_and_hasher(sorted.len(), Default::default());
    let mut out = Vec::new();
    for &start in &sorted {
        if !seen.insert(start) {
            continue;
        }
        let mut cluster = vec![start];
        let mut i = 0;
        while i < cluster.len() {
            let e = cluster[i];
            i += 1;
            for &n in mesh.cell(e) {
                for &f in adj.of(n) {
                    if member.contains(&f) && seen.insert(f) {
                        cluster.push(f);
                    }
                }
            }
        }
        cluster.sort_unstable();
        out.push(cluster);
    }
    out
}

/// Greedy colouring of regions: regions of one colour share no element.
/// Returns the colour of each region (first come, smallest colour).
pub(crate) fn colour(regions: &[Vec<usize>]) -> Vec<usize> {
    let mut owners: HashMap<usize, Vec<usize>> = HashMap::default();
    let mut colours = Vec::with_capacity(regions.len());
    for (i, r) in regions.iter().enumerate() {
        let mut used: Vec<usize> = Vec::new();
        for e in r {
            if let Some(list) = owners.get(e) {
                used.extend(list.iter().map(|&j| colours[j]));
            }
        }
        used.sort_unstable();
        used.dedup();
        let c = (0..).find(|c| used.binary_search(c).is_err()).expect("a free colour exists");
        colours.push(c);
        for &e in r {
            owners.entry(e).or_default().push(i);
        }
    }
    colours
}

/// Whether `node` lies on a face that only one element has.
pub(crate) fn is_boundary_node(mesh: &Mesh, adj: &Adjacency, node: usize) -> bool {
    // Every face through the node, as its sorted node list: the node is
    // interior exactly when each face appears twice.
    let mut faces: Vec<[usize; 4]> = Vec::with_capacity(32);
    for &e in adj.of(node) {
        let nodes = mesh.cell(e);
        for face in mesh.cell_type(e).faces() {
            if face.iter().any(|&l| nodes[l] == node) {
                let mut key = [usize::MAX; 4];
                for (k, &l) in key.iter_mut().zip(face.iter()) {
                    *k = nodes[l];
                }
                key.sort_unstable();
                faces.push(key);
            }
        }
    }
    faces.sort_unstable();
    let mut i = 0;
    while i < faces.len() {
        let mut j = i + 1;
        while j < faces.len() && faces[j] == faces[i] {
            j += 1;
        }
        if j - i == 1 {
            return true;
        }
        i = j;
    }
    false
}

/// A set of elements and the free nodes that only they touch.
#[derive(Clone, Debug)]
pub(crate) struct Component {
    /// Elements with at least one free node, sorted.
    pub elements: Vec<usize>,
    /// Free nodes, sorted.
    pub free: Vec<usize>,
}

/// Splits a region into independent components.
///
/// A node is free when every element around it is in the region and it is
/// not pinned. Components are connected through free nodes; they share no
/// free node, so they can be solved apart.
pub(crate) fn components(
    mesh: &Mesh,
    adj: &Adjacency,
    region: &[usize],
    pinned: impl Fn(usize) -> bool,
) -> Vec<Component> {
    let in_region: HashSet<usize> = region.iter().copied().collect();
    // Free nodes, in first-seen order (deterministic), then sorted.
    let mut seen = HashSet::default();
    let mut free = Vec::new();
    for &e in region {
        for &n in mesh.cell(e) {
            if seen.insert(n) && !pinned(n) && adj.of(n).iter().all(|f| in_region.contains(f)) {
                free.push(n);
            }
        }
    }
    free.sort_unstable();
    // Union-find over the free nodes, joined through shared elements.
    let index: HashMap<usize, usize> = free.iter().enumerate().map(|(i, &n)| (n, i)).collect();
    let mut parent: Vec<usize> = (0..free.len()).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for &e in region {
        let mut first = None;
        for n in mesh.cell(e) {
            if let Some(&i) = index.get(n) {
                match first {
                    None => first = Some(i),
                    Some(f) => {
                        let (a, b) = (find(&mut parent, f), find(&mut parent, i));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            }
        }
    }
    let mut root_to_comp: HashMap<usize, usize> = HashMap::default();
    let mut comps: Vec<Component> = Vec::new();
    for (i, &node) in free.iter().enumerate() {
        let r = find(&mut parent, i);
        let c = *root_to_comp.entry(r).or_insert_with(|| {
            comps.push(Component { elements: Vec::new(), free: Vec::new() });
            comps.len() - 1
        });
        comps[c].free.push(node);
    }
    for &e in region {
        if let Some(i) = mesh.cell(e).iter().find_map(|n| index.get(n)) {
            let r = find(&mut parent, *i);
            comps[root_to_comp[&r]].elements.push(e);
        }
    }
    comps
}
