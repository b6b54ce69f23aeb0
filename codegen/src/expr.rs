//! Stage 3: the symbolic expression DAG.
//!
//! Every scalar is an integer id into one arena. Nodes are hash-consed, so an
//! expression built twice is stored once (structural common-subexpression
//! elimination), and the constructors fold constants and apply the cheap
//! algebraic identities (x·0, x·1, x+0, −(−x), c₁·(c₂·x), x + x, c₁x + c₂x).
//! Children always have smaller ids than their parents, so the arena order is a
//! topological order and evaluation is one forward pass.

use std::collections::HashMap;

/// Index of a node in an [`Arena`].
pub type Id = u32;

/// One node of the DAG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A numeric constant, stored as its bit pattern (−0 is normalized to +0).
    Const(u64),
    /// An input variable (see [`Arena::var_names`]).
    Var(u32),
    /// Sum of two nodes (children ordered by id).
    Add(Id, Id),
    /// Product of two nodes (children ordered by id).
    Mul(Id, Id),
    /// Negation.
    Neg(Id),
    /// Sine of an input variable.
    Sin(u32),
    /// Cosine of an input variable.
    Cos(u32),
}

/// The arena holding every node, with the hash-consing table.
#[derive(Clone, Debug, Default)]
pub struct Arena {
    nodes: Vec<Node>,
    table: HashMap<Node, Id>,
    /// Name of each input variable, by variable index.
    pub var_names: Vec<String>,
    var_ids: Vec<Id>,
}

/// Id of the constant 0 (always node 0).
pub const ZERO: Id = 0;
/// Id of the constant 1 (always node 1).
pub const ONE: Id = 1;

impl Arena {
    /// An empty arena holding only the constants 0 and 1.
    pub fn new() -> Self {
        let mut a = Arena::default();
        let z = a.constant(0.0);
        let o = a.constant(1.0);
        debug_assert!(z == ZERO && o == ONE);
        a
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True when the arena holds no node (never after [`Arena::new`]).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The node with this id.
    pub fn node(&self, id: Id) -> Node {
        self.nodes[id as usize]
    }

    /// All nodes in topological order.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The id of this exact node if it is already in the arena (children of `Add`/`Mul`
    /// must be given in ascending order, as they are stored).
    pub fn find(&self, n: Node) -> Option<Id> {
        self.table.get(&n).copied()
    }

    fn intern(&mut self, n: Node) -> Id {
        if let Some(&id) = self.table.get(&n) {
            return id;
        }
        let id = self.nodes.len() as Id;
        self.nodes.push(n);
        self.table.insert(n, id);
        id
    }

    /// Copies the nodes that `roots` depend on in `from` into this arena, node for node (no
    /// folding, so the structure and its operation count are kept), and returns the roots' ids
    /// here. `from` must declare the same variables, as a clone of this arena does: the
    /// generator optimizes each function in such a clone, so that no function's rewrite sees
    /// nodes another function's rewrite left behind (see [`crate::generate`]).
    pub fn import(&mut self, from: &Arena, roots: &[Id]) -> Vec<Id> {
        let n = from.len();
        let mut need = vec![false; n];
        let mut stack = roots.to_vec();
        while let Some(x) = stack.pop() {
            if std::mem::replace(&mut need[x as usize], true) {
                continue;
            }
            match from.node(x) {
                Node::Add(a, b) | Node::Mul(a, b) => stack.extend([a, b]),
                Node::Neg(a) => stack.push(a),
                _ => {}
            }
        }
        let mut map: Vec<Id> = vec![ZERO; n];
        let ordered = |x: Id, y: Id| if x <= y { (x, y) } else { (y, x) };
        for id in 0..n {
            if !need[id] {
                continue;
            }
            let node = match from.node(id as Id) {
                Node::Add(a, b) => {
                    let (x, y) = ordered(map[a as usize], map[b as usize]);
                    Node::Add(x, y)
                }
                // A numeric factor stays first (see `Arena::mul`).
                Node::Mul(a, b) if from.as_const(a).is_some() => {
                    Node::Mul(map[a as usize], map[b as usize])
                }
                Node::Mul(a, b) => {
                    let (x, y) = ordered(map[a as usize], map[b as usize]);
                    Node::Mul(x, y)
                }
                Node::Neg(a) => Node::Neg(map[a as usize]),
                // Constants, variables and their sin/cos mean the same in both arenas.
                leaf => leaf,
            };
            map[id] = self.intern(node);
        }
        roots.iter().map(|&r| map[r as usize]).collect()
    }

    /// A new input variable.
    pub fn new_var(&mut self, name: &str) -> Id {
        let k = self.var_names.len() as u32;
        self.var_names.push(name.to_string());
        let id = self.intern(Node::Var(k));
        self.var_ids.push(id);
        id
    }

    /// Node id of input variable number `k`.
    pub fn var_id(&self, k: u32) -> Id {
        self.var_ids[k as usize]
    }

    /// The value of a constant node, if it is one.
    pub fn as_const(&self, id: Id) -> Option<f64> {
        match self.nodes[id as usize] {
            Node::Const(b) => Some(f64::from_bits(b)),
            _ => None,
        }
    }

    /// A numeric constant.
    pub fn constant(&mut self, x: f64) -> Id {
        let x = if x == 0.0 { 0.0 } else { x };
        self.intern(Node::Const(x.to_bits()))
    }

    /// Splits a node into (numeric coefficient, rest): `c·x → (c, x)`, `−x → (−1, x)`.
    fn split_coef(&self, id: Id) -> (f64, Id) {
        match self.nodes[id as usize] {
            Node::Mul(a, b) => match self.as_const(a) {
                Some(c) => (c, b),
                None => (1.0, id),
            },
            Node::Neg(a) => {
                let (c, x) = self.split_coef(a);
                (-c, x)
            }
            _ => (1.0, id),
        }
    }

    /// `x + c → (c, x)` for a sum with a numeric constant term.
    fn split_const_add(&self, id: Id) -> Option<(f64, Id)> {
        match self.nodes[id as usize] {
            Node::Add(p, q) => match (self.as_const(p), self.as_const(q)) {
                (Some(c), None) => Some((c, q)),
                (None, Some(c)) => Some((c, p)),
                _ => None,
            },
            _ => None,
        }
    }

    /// `c · x` for a numeric coefficient.
    pub fn scale(&mut self, c: f64, x: Id) -> Id {
        let k = self.constant(c);
        self.mul(k, x)
    }

    /// `a + b`.
    pub fn add(&mut self, a: Id, b: Id) -> Id {
        match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => return self.constant(x + y),
            (Some(0.0), None) => return b,
            (None, Some(0.0)) => return a,
            _ => {}
        }
        // Gather numeric constants: (x + c₁) + c₂ = x + (c₁ + c₂), (x + c₁) + y = (x + y) + c₁.
        if let Some((c1, x)) = self.split_const_add(a) {
            if let Some(c2) = self.as_const(b) {
                let k = self.constant(c1 + c2);
                return self.add(x, k);
            }
            let s = self.add(x, b);
            let k = self.constant(c1);
            return self.add(s, k);
        }
        if let Some((c1, x)) = self.split_const_add(b) {
            if let Some(c2) = self.as_const(a) {
                let k = self.constant(c1 + c2);
                return self.add(x, k);
            }
            let s = self.add(a, x);
            let k = self.constant(c1);
            return self.add(s, k);
        }
        // Collect like terms: c₁x + c₂x = (c₁ + c₂)x.
        let (ca, xa) = self.split_coef(a);
        let (cb, xb) = self.split_coef(b);
        if xa == xb && self.as_const(xa).is_none() {
            return self.scale(ca + cb, xa);
        }
        if let (Node::Neg(x), Node::Neg(y)) = (self.node(a), self.node(b)) {
            let s = self.add(x, y);
            return self.neg(s);
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Node::Add(a, b))
    }

    /// `a − b`.
    pub fn sub(&mut self, a: Id, b: Id) -> Id {
        let nb = self.neg(b);
        self.add(a, nb)
    }

    /// `−a`.
    pub fn neg(&mut self, a: Id) -> Id {
        match self.node(a) {
            Node::Const(b) => self.constant(-f64::from_bits(b)),
            Node::Neg(x) => x,
            Node::Mul(c, x) if self.as_const(c).is_some() => {
                let c = self.as_const(c).unwrap_or(1.0);
                self.scale(-c, x)
            }
            _ => self.intern(Node::Neg(a)),
        }
    }

    /// `a · b`.
    pub fn mul(&mut self, a: Id, b: Id) -> Id {
        let (a, b) = match (self.as_const(a), self.as_const(b)) {
            (Some(x), Some(y)) => return self.constant(x * y),
            (None, Some(_)) => (b, a),
            _ => (a, b),
        };
        if let Some(c) = self.as_const(a) {
            // a is the constant.
            if c == 0.0 {
                return ZERO;
            }
            if c == 1.0 {
                return b;
            }
            if c == -1.0 {
                return self.neg(b);
            }
            match self.node(b) {
                Node::Neg(x) => return self.scale(-c, x),
                Node::Mul(k, x) if self.as_const(k).is_some() => {
                    let k = self.as_const(k).unwrap_or(1.0);
                    return self.scale(c * k, x);
                }
                _ => {}
            }
            return self.intern(Node::Mul(a, b));
        }
        // Pull signs out of products (they fold into subtractions). Numeric coefficients
        // stay inside: `(m·x)·y` reuses `m·x` across many products, which is cheaper than
        // re-multiplying every product by m.
        if let Node::Neg(x) = self.node(a) {
            let p = self.mul(x, b);
            return self.neg(p);
        }
        if let Node::Neg(y) = self.node(b) {
            let p = self.mul(a, y);
            return self.neg(p);
        }
        let (a, b) = if a <= b { (a, b) } else { (b, a) };
        self.intern(Node::Mul(a, b))
    }

    /// `sin(var)` for an input variable node.
    pub fn sin(&mut self, var: Id) -> Id {
        match self.node(var) {
            Node::Var(k) => self.intern(Node::Sin(k)),
            _ => unreachable_var(),
        }
    }

    /// `cos(var)` for an input variable node.
    pub fn cos(&mut self, var: Id) -> Id {
        match self.node(var) {
            Node::Var(k) => self.intern(Node::Cos(k)),
            _ => unreachable_var(),
        }
    }

    /// Sum of many terms.
    pub fn sum(&mut self, terms: impl IntoIterator<Item = Id>) -> Id {
        let mut acc = ZERO;
        for t in terms {
            acc = self.add(acc, t);
        }
        acc
    }

    /// Dot product of two equal-length lists.
    pub fn dot(&mut self, a: &[Id], b: &[Id]) -> Id {
        let mut acc = ZERO;
        for (&x, &y) in a.iter().zip(b) {
            let p = self.mul(x, y);
            acc = self.add(acc, p);
        }
        acc
    }

    /// Evaluates every node for the given variable values (indexed by variable number).
    pub fn eval(&self, vars: &[f64]) -> Vec<f64> {
        let mut val: Vec<f64> = Vec::with_capacity(self.nodes.len());
        for n in &self.nodes {
            let x = match *n {
                Node::Const(b) => f64::from_bits(b),
                Node::Var(k) => vars[k as usize],
                Node::Add(a, b) => val[a as usize] + val[b as usize],
                Node::Mul(a, b) => val[a as usize] * val[b as usize],
                Node::Neg(a) => -val[a as usize],
                Node::Sin(k) => vars[k as usize].sin(),
                Node::Cos(k) => vars[k as usize].cos(),
            };
            val.push(x);
        }
        val
    }

    /// Exact time derivative of `id`, given `dvar(k)`: the derivative of variable `k`
    /// (None when the variable's derivative is unknown, e.g. a velocity).
    /// `memo` caches results between calls that share the same `dvar`.
    pub fn time_derivative(
        &mut self,
        id: Id,
        dvar: &dyn Fn(&mut Arena, u32) -> Option<Id>,
        memo: &mut HashMap<Id, Id>,
    ) -> Option<Id> {
        // Iterative post-order to avoid deep recursion on long chains.
        let mut stack = vec![(id, false)];
        while let Some((n, expanded)) = stack.pop() {
            if memo.contains_key(&n) {
                continue;
            }
            let node = self.node(n);
            let children: Vec<Id> = match node {
                Node::Add(a, b) | Node::Mul(a, b) => vec![a, b],
                Node::Neg(a) => vec![a],
                _ => vec![],
            };
            if !expanded && children.iter().any(|c| !memo.contains_key(c)) {
                stack.push((n, true));
                for c in children {
                    if !memo.contains_key(&c) {
                        stack.push((c, false));
                    }
                }
                continue;
            }
            let d = match node {
                Node::Const(_) => ZERO,
                Node::Var(k) => dvar(self, k)?,
                Node::Sin(k) => {
                    let v = self.intern(Node::Var(k));
                    let dv = dvar(self, k)?;
                    let c = self.cos(v);
                    self.mul(c, dv)
                }
                Node::Cos(k) => {
                    let v = self.intern(Node::Var(k));
                    let dv = dvar(self, k)?;
                    let s = self.sin(v);
                    let p = self.mul(s, dv);
                    self.neg(p)
                }
                Node::Add(a, b) => {
                    let (da, db) = (memo[&a], memo[&b]);
                    self.add(da, db)
                }
                Node::Mul(a, b) => {
                    let (da, db) = (memo[&a], memo[&b]);
                    let x = self.mul(da, b);
                    let y = self.mul(a, db);
                    self.add(x, y)
                }
                Node::Neg(a) => {
                    let da = memo[&a];
                    self.neg(da)
                }
            };
            memo.insert(n, d);
        }
        memo.get(&id).copied()
    }
}

#[cold]
fn unreachable_var() -> ! {
    // Internal invariant: the tracer only takes sin/cos of joint-angle variables.
    panic!("codegen internal error: sin/cos of a non-variable node")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folding_rules() {
        let mut a = Arena::new();
        let x = a.new_var("x");
        let y = a.new_var("y");
        let two = a.constant(2.0);
        assert_eq!(a.mul(x, ZERO), ZERO);
        assert_eq!(a.mul(x, ONE), x);
        assert_eq!(a.add(x, ZERO), x);
        let nx = a.neg(x);
        assert_eq!(a.neg(nx), x);
        assert_eq!(a.add(x, nx), ZERO);
        let xx = a.add(x, x);
        assert_eq!(xx, a.mul(two, x));
        let c = a.constant(3.0);
        let d = a.add(two, c);
        assert_eq!(a.as_const(d), Some(5.0));
        let p = a.mul(x, y);
        assert_eq!(p, a.mul(y, x));
        let before = a.len();
        let _ = a.mul(y, x);
        assert_eq!(a.len(), before, "hash-consed");
        let s = a.sin(x);
        assert_eq!(s, a.sin(x));
    }

    #[test]
    fn import_keeps_structure_and_values() {
        let mut a = Arena::new();
        let x = a.new_var("x");
        let y = a.new_var("y");
        let xy = a.mul(x, y);
        let mut b = a.clone();
        // Nodes the copy grows, some of them also made in `a` meanwhile (in another order).
        let s = b.add(xy, y);
        let t = b.scale(2.5, s);
        let u = b.neg(t);
        let w = b.mul(u, x);
        let _ = a.scale(2.5, y);
        let s_a = a.add(xy, y);
        let r = a.import(&b, &[w, s]);
        assert_eq!(r[1], s_a, "an existing node is found, not copied");
        let pa = crate::optimize::schedule(&a, &r);
        let pb = crate::optimize::schedule(&b, &[w, s]);
        assert_eq!(pa.counts, pb.counts);
        let (va, vb) = (a.eval(&[0.3, -1.7]), b.eval(&[0.3, -1.7]));
        assert_eq!(va[r[0] as usize], vb[w as usize]);
        assert_eq!(va[r[1] as usize], vb[s as usize]);
    }

    #[test]
    fn derivative_of_product() {
        let mut a = Arena::new();
        let t = a.new_var("t");
        let td = a.new_var("td");
        let s = a.sin(t);
        let c = a.cos(t);
        let e = a.mul(s, c);
        let mut memo = HashMap::new();
        let d = a
            .time_derivative(e, &|_, k| if k == 0 { Some(td) } else { None }, &mut memo)
            .expect("derivable");
        let v = a.eval(&[0.3, 1.7]);
        let expect = (2.0f64 * 0.3).cos() * 1.7;
        assert!((v[d as usize] - expect).abs() < 1e-14);
    }
}
