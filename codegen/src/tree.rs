//! Stage 2: the kinematic tree.
//!
//! A validated [`Model`] lists bodies parents-first. This stage adds what the
//! tracer needs about the topology: each body's children, its ancestor chain,
//! and its *support*, the joint coordinates that move it. Columns outside a
//! body's support are structurally zero, so the tracer never builds them.

use crate::model::{Base, Model};

/// Topology of a model's body tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    /// Parent of each body (None for the root).
    pub parent: Vec<Option<usize>>,
    /// Children of each body, in model order.
    pub children: Vec<Vec<usize>>,
    /// Coordinates (indices into `Model::coordinates`) that move each body, root-first.
    pub support: Vec<Vec<usize>>,
    /// Depth of each body (root = 0).
    pub depth: Vec<usize>,
    /// True for a floating base.
    pub floating: bool,
    /// Number of joint coordinates.
    pub nj: usize,
    /// Number of generalized velocities.
    pub nv: usize,
}

impl Tree {
    /// Builds the tree of a validated model.
    pub fn new(model: &Model) -> Tree {
        let n = model.bodies.len();
        let parent: Vec<Option<usize>> = model.bodies.iter().map(|b| b.parent).collect();
        let mut children = vec![Vec::new(); n];
        let mut support: Vec<Vec<usize>> = vec![Vec::new(); n];
        let mut depth = vec![0; n];
        for (i, b) in model.bodies.iter().enumerate() {
            if let Some(p) = b.parent {
                children[p].push(i);
                support[i] = support[p].clone();
                depth[i] = depth[p] + 1;
            }
            support[i].extend(b.joints.iter().map(|j| j.coordinate));
        }
        Tree {
            parent,
            children,
            support,
            depth,
            floating: model.base == Base::Floating,
            nj: model.nj(),
            nv: model.nv(),
        }
    }

    /// True when two coordinates both move some common body, i.e. their
    /// mass-matrix entry can be non-zero.
    pub fn coupled(&self, a: usize, b: usize) -> bool {
        self.support
            .iter()
            .any(|s| s.contains(&a) && s.contains(&b))
    }
}
