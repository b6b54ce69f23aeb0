//! Stage 7: emit Rust source with quote/proc-macro2, parse it back with syn,
//! and format it with prettyplease.
//!
//! The emitted text is meant to be `include!`d inside a `mod` of the
//! `generated` crate (so it has no inner attributes) and refers to
//! `crate::{nalgebra, Dynamics, FloatingConfig, FixedConfig, ModelEntry, sin_cos, sin_cos_n, fma, F2}`
//! and the crate's slice helpers.

use crate::expr::{Arena, Id, Node};
use crate::lanes::Lanes;
use crate::model::Model;
use crate::optimize::{OpCounts, Program};
use crate::trace::{Traced, VarKind};
use proc_macro2::{Ident, Literal, TokenStream};
use quote::{format_ident, quote};
use std::collections::HashMap;

mod lanes;
pub use lanes::MAX_PARITY_SEARCH;
use lanes::lane_body;

/// One function to emit: name, doc line, programs' roots layout.
pub struct FunctionSpec<'a> {
    /// Function name.
    pub name: &'static str,
    /// Doc comment (first line).
    pub doc: &'static str,
    /// Scheduled code.
    pub program: &'a Program,
    /// Output shapes in order: true = matrix (nv×nv row-major roots), false = vector (nv roots).
    /// More than one output returns a tuple.
    pub outputs: &'static [bool],
    /// Whether the function takes the velocity argument.
    pub takes_v: bool,
    /// Emit the function as output `.1` (the index) of another emitted function with the same
    /// arguments instead of its own body (one copy of large code; see `codegen::generate`).
    pub delegate: Option<(&'static str, usize)>,
    /// Mirrored pairs to compute in two-lane vectors ([`crate::lanes`]); unchunked functions only.
    pub lanes: Option<&'a Lanes>,
}

fn var_ident(kind: VarKind) -> Ident {
    match kind {
        VarKind::Rot(i, j) => format_ident!("r{}{}", i, j),
        VarKind::Pos(i) => format_ident!("p{}", i),
        VarKind::Theta(c) => format_ident!("th{}", c),
        VarKind::Vel(i) => format_ident!("v{}", i),
    }
}

fn lit_f64(x: f64) -> Result<Literal, String> {
    if !x.is_finite() {
        return Err(format!("non-finite constant {x} in generated code"));
    }
    // `{:?}` prints the shortest text that round-trips; it always carries a '.' or 'e'.
    let s = format!("{x:?}");
    s.parse::<Literal>()
        .map_err(|e| format!("cannot form literal {s}: {e}"))
}

/// Names of the module-level constants (`K0`, `K1`, …) of every constant node any function uses.
pub fn constant_table(
    arena: &Arena,
    programs: &[&Program],
) -> Result<(HashMap<Id, Ident>, TokenStream), String> {
    let mut ids: Vec<Id> = programs
        .iter()
        .flat_map(|p| p.consts.iter().copied())
        .collect();
    ids.sort_unstable();
    ids.dedup();
    let mut names = HashMap::new();
    let mut items = Vec::new();
    let mut k = 0usize;
    for id in ids {
        let x = arena.as_const(id).unwrap_or(0.0);
        if x == 0.0 {
            continue; // written as 0.0 inline
        }
        let name = format_ident!("K{}", k);
        k += 1;
        let lit = lit_f64(x.abs())?;
        let value = if x < 0.0 { quote!(-#lit) } else { quote!(#lit) };
        items.push(quote! { const #name: f64 = #value; });
        names.insert(id, name);
    }
    Ok((names, quote! { #(#items)* }))
}

/// The body statements and output expressions of one function.
fn function_body(
    t: &Traced,
    spec: &FunctionSpec<'_>,
    consts: &HashMap<Id, Ident>,
    chunk: bool,
) -> Result<(TokenStream, Vec<TokenStream>), String> {
    if chunk {
        return chunked_body(t, spec, consts);
    }
    if let Some(lanes) = spec.lanes.filter(|l| !l.is_empty()) {
        return Ok((lane_body(t, spec, consts, lanes)?, Vec::new()));
    }
    let arena = &t.arena;
    let p = spec.program;
    let (mut stmts, mut names) = prologue(t, p);
    for (&id, name) in consts {
        names.insert(id, quote!(#name));
    }
    let name_of = |names: &HashMap<Id, TokenStream>, id: Id| lookup(arena, names, id);
    let plan = StorePlan::new(arena, p, spec.outputs, t.nv);
    let root_expr = |names: &HashMap<Id, TokenStream>, id: Id| -> Result<TokenStream, String> {
        if let Node::Neg(y) = arena.node(id)
            && p.folded_neg[id as usize]
        {
            let y = name_of(names, y)?;
            return Ok(quote!(-#y));
        }
        name_of(names, id)
    };
    stmts.extend(output_declarations(spec.outputs));
    for &(k, r) in &plan.early {
        let e = root_expr(&names, r)?;
        stmts.push(plan.slots[k].store(&e));
    }
    let fusion = fma_fusion(arena, p);
    let absorbed: std::collections::HashSet<Id> = fusion.values().map(|f| f.product).collect();
    for (n, &id) in p.lets.iter().enumerate() {
        if absorbed.contains(&id) {
            continue; // emitted inside the sum that is its only use
        }
        let tmp = format_ident!("t{}", n);
        let rhs = match fusion.get(&id) {
            Some(f) => fma_rhs(arena, p, f, &|x| name_of(&names, x))?,
            None => let_rhs(arena, p, id, &|x| name_of(&names, x))?,
        };
        stmts.push(quote! { let #tmp = #rhs; });
        names.insert(id, quote!(#tmp));
        for &(k, r) in plan.after(id) {
            let e = root_expr(&names, r)?;
            stmts.push(plan.slots[k].store(&e));
        }
    }
    let ret = output_arrays(spec.outputs);
    Ok((quote! { #(#stmts)* #ret }, Vec::new()))
}

/// The name of node `id` (a zero constant is written `0.0`).
fn lookup(arena: &Arena, names: &HashMap<Id, TokenStream>, id: Id) -> Result<TokenStream, String> {
    if arena.as_const(id) == Some(0.0) {
        return Ok(quote!(0.0));
    }
    names
        .get(&id)
        .cloned()
        .ok_or_else(|| format!("internal: node {id} used before definition"))
}

/// The input loads and the trigonometry of a function, and the names they give to the
/// variable, sine and cosine nodes.
fn prologue(t: &Traced, p: &Program) -> (Vec<TokenStream>, HashMap<Id, TokenStream>) {
    prologue_with_trig(t, p, &p.trig_vars)
}

/// [`prologue`] with the angles of the one `sin_cos_n` call in the order `trig_vars` (a
/// permutation of `p.trig_vars`).
fn prologue_with_trig(
    t: &Traced,
    p: &Program,
    trig_vars: &[u32],
) -> (Vec<TokenStream>, HashMap<Id, TokenStream>) {
    let arena = &t.arena;
    let mut names: HashMap<Id, TokenStream> = HashMap::new();
    let mut stmts = Vec::new();
    for &k in &p.vars {
        let kind = t.vars[k as usize];
        let ident = var_ident(kind);
        let access = var_access(kind);
        stmts.push(quote! { let #ident = #access; });
        names.insert(arena.var_id(k), quote!(#ident));
    }
    stmts.push(trig_statement(t, trig_vars));
    for (id, node) in arena.nodes().iter().enumerate() {
        match *node {
            Node::Sin(k) => {
                let s = format_ident!("s{}", k);
                names.insert(id as Id, quote!(#s));
            }
            Node::Cos(k) => {
                let c = format_ident!("c{}", k);
                names.insert(id as Id, quote!(#c));
            }
            _ => {}
        }
    }
    (stmts, names)
}

/// Where and when each output entry is stored: as soon as its value exists, so that no output
/// stays live in a register (or a spill slot) until the end of the function. Zero entries are
/// stored too: with every byte written, LLVM drops most of the arrays' zeroing.
struct StorePlan {
    slots: Vec<Slot>,
    /// Roots (by position) stored right after the let they are read from.
    stores_after: HashMap<Id, Vec<(usize, Id)>>,
    /// Roots that are inputs or constants, stored first.
    early: Vec<(usize, Id)>,
}

impl StorePlan {
    fn new(arena: &Arena, p: &Program, outputs: &[bool], nv: usize) -> Self {
        let slots = output_slots(outputs, nv, &p.roots);
        let anchor = |id: Id| -> Option<Id> {
            let x = match arena.node(id) {
                Node::Neg(y) if p.folded_neg[id as usize] => y,
                _ => id,
            };
            matches!(arena.node(x), Node::Add(..) | Node::Mul(..) | Node::Neg(_)).then_some(x)
        };
        let mut stores_after: HashMap<Id, Vec<(usize, Id)>> = HashMap::new();
        let mut early: Vec<(usize, Id)> = Vec::new();
        for (k, &r) in p.roots.iter().enumerate() {
            match anchor(r) {
                Some(x) => stores_after.entry(x).or_default().push((k, r)),
                None => early.push((k, r)),
            }
        }
        StorePlan {
            slots,
            stores_after,
            early,
        }
    }

    fn after(&self, id: Id) -> &[(usize, Id)] {
        self.stores_after.get(&id).map(Vec::as_slice).unwrap_or(&[])
    }
}

impl FunctionSpec<'_> {
    /// Pairs computed in two lanes in the unchunked (release) function.
    pub fn emitted_pairs(&self) -> usize {
        match self.lanes {
            Some(l)
                if self.delegate.is_none() && self.program.lets.len() <= RELEASE_CHUNK_LIMIT =>
            {
                l.pairs.len()
            }
            _ => 0,
        }
    }
}

/// Functions with more `let`s than this are split into chunks in debug builds: rustc 1.95
/// overflows its stack on long generated functions at opt-level 0 (chain12's 3,300-let
/// `momentum` did, even with line-tables-only debug info). Optimized builds get the
/// unchunked function (`#[cfg(not(debug_assertions))]`) up to [`RELEASE_CHUNK_LIMIT`].
pub const CHUNK_LIMIT: usize = 1000;
/// Above this many `let`s the function is chunked in every profile (compile time at O3).
pub const RELEASE_CHUNK_LIMIT: usize = 4000;
/// Statements per chunk (1500 still overflowed rustc's stack in a dev build of chain12; 500 does not).
pub const CHUNK_SIZE: usize = 500;

fn var_access(kind: VarKind) -> TokenStream {
    match kind {
        VarKind::Rot(i, j) => {
            let (i, j) = (Literal::usize_unsuffixed(i), Literal::usize_unsuffixed(j));
            quote!(q.rotation.data.0[#j][#i])
        }
        VarKind::Pos(i) => {
            let i = Literal::usize_unsuffixed(i);
            quote!(q.position.data.0[0][#i])
        }
        VarKind::Theta(c) => {
            let c = Literal::usize_unsuffixed(c);
            quote!(q.joints.data.0[0][#c])
        }
        VarKind::Vel(i) => {
            let i = Literal::usize_unsuffixed(i);
            quote!(v.data.0[0][#i])
        }
    }
}

/// The operands a scheduled node reads (a folded negation is read through).
fn operands(arena: &Arena, p: &Program, id: Id) -> Vec<Id> {
    let through = |x: Id| match arena.node(x) {
        Node::Neg(y) if p.folded_neg[x as usize] => y,
        _ => x,
    };
    match arena.node(id) {
        Node::Add(a, b) => vec![through(a), through(b)],
        Node::Mul(a, b) => vec![a, b],
        Node::Neg(a) => vec![a],
        _ => vec![],
    }
}

/// Right-hand side of one scheduled node, given how to name its operands.
fn let_rhs(
    arena: &Arena,
    p: &Program,
    id: Id,
    name: &dyn Fn(Id) -> Result<TokenStream, String>,
) -> Result<TokenStream, String> {
    Ok(match arena.node(id) {
        Node::Add(a, b) => {
            let folded = |x: Id| match arena.node(x) {
                Node::Neg(y) if p.folded_neg[x as usize] => Some(y),
                _ => None,
            };
            if let Some(y) = folded(b) {
                let (a, y) = (name(a)?, name(y)?);
                quote!(#a - #y)
            } else if let Some(y) = folded(a) {
                let (b, y) = (name(b)?, name(y)?);
                quote!(#b - #y)
            } else {
                let (a, b) = (name(a)?, name(b)?);
                quote!(#a + #b)
            }
        }
        Node::Mul(a, b) => {
            let (a, b) = (name(a)?, name(b)?);
            quote!(#a * #b)
        }
        Node::Neg(a) => {
            let a = name(a)?;
            quote!(-#a)
        }
        other => return Err(format!("internal: unexpected scheduled node {other:?}")),
    })
}

/// A long function split into chunks, each in its own module, passing
/// the values that cross chunk boundaries through one fixed-size register array.
fn chunked_body(
    t: &Traced,
    spec: &FunctionSpec<'_>,
    consts: &HashMap<Id, Ident>,
) -> Result<(TokenStream, Vec<TokenStream>), String> {
    let arena = &t.arena;
    let p = spec.program;
    let nchunks = p.lets.len().div_ceil(CHUNK_SIZE);
    let mut def: HashMap<Id, (usize, usize)> = HashMap::new(); // id → (chunk, let number)
    for (n, &id) in p.lets.iter().enumerate() {
        def.insert(id, (n / CHUNK_SIZE, n));
    }
    let is_trig = |id: Id| matches!(arena.node(id), Node::Sin(_) | Node::Cos(_));
    // A product is folded only into a sum of its own chunk.
    let mut fusion = fma_fusion(arena, p);
    fusion.retain(|sum, f| def.get(sum).map(|d| d.0) == def.get(&f.product).map(|d| d.0));
    let absorbed: std::collections::HashSet<Id> = fusion.values().map(|f| f.product).collect();
    // Registers: lets used outside their chunk, trig values used in chunks.
    let mut reg: HashMap<Id, usize> = HashMap::new();
    let mut order: Vec<Id> = Vec::new();
    let mut need = |id: Id, reg: &mut HashMap<Id, usize>| {
        if let std::collections::hash_map::Entry::Vacant(e) = reg.entry(id) {
            e.insert(order.len());
            order.push(id);
        }
    };
    for (n, &id) in p.lets.iter().enumerate() {
        let k = n / CHUNK_SIZE;
        for o in operands(arena, p, id) {
            if is_trig(o) || def.get(&o).is_some_and(|&(c, _)| c != k) {
                need(o, &mut reg);
            }
        }
    }
    let root_operand = |id: Id| match arena.node(id) {
        Node::Neg(y) if p.folded_neg[id as usize] => y,
        _ => id,
    };
    // Outputs are stored by the chunk that computes them (into the output arrays, passed down),
    // or by the main function when they are inputs, constants or trigonometry.
    let slots = output_slots(spec.outputs, t.nv, &p.roots);
    let mut stores_after: HashMap<Id, Vec<(usize, Id)>> = HashMap::new();
    let mut early: Vec<(usize, Id)> = Vec::new();
    for (k, &r) in p.roots.iter().enumerate() {
        let o = root_operand(r);
        if def.contains_key(&o) {
            stores_after.entry(o).or_default().push((k, r));
        } else {
            early.push((k, r));
        }
    }
    let out_params: Vec<TokenStream> = spec
        .outputs
        .iter()
        .enumerate()
        .map(|(k, &m)| {
            let o = format_ident!("out{}", k);
            if m {
                quote!(#o: &mut [[f64; NV]; NV])
            } else {
                quote!(#o: &mut [f64; NV])
            }
        })
        .collect();
    let out_args: Vec<TokenStream> = (0..spec.outputs.len())
        .map(|k| {
            let o = format_ident!("out{}", k);
            quote!(&mut #o)
        })
        .collect();
    let nreg = Literal::usize_unsuffixed(order.len().max(1));
    let reg_lit = |id: Id| Literal::usize_unsuffixed(reg[&id]);
    let base_name = |id: Id| -> Option<TokenStream> {
        if arena.as_const(id) == Some(0.0) {
            return Some(quote!(0.0));
        }
        if let Some(k) = consts.get(&id) {
            return Some(quote!(#k));
        }
        match arena.node(id) {
            Node::Var(k) => {
                let i = var_ident(t.vars[k as usize]);
                Some(quote!(#i))
            }
            Node::Sin(k) => {
                let i = format_ident!("s{}", k);
                Some(quote!(#i))
            }
            Node::Cos(k) => {
                let i = format_ident!("c{}", k);
                Some(quote!(#i))
            }
            _ => None,
        }
    };
    let sig_v = if spec.takes_v {
        quote!(v: &SVector<f64, NV>,)
    } else {
        quote!()
    };
    let call_v = if spec.takes_v { quote!(v,) } else { quote!() };
    let unused = if spec.takes_v {
        quote!(let _ = (q, v);)
    } else {
        quote!(let _ = q;)
    };
    let mut items = Vec::new();
    let mut calls = Vec::new();
    for k in 0..nchunks {
        let lets = &p.lets[k * CHUNK_SIZE..((k + 1) * CHUNK_SIZE).min(p.lets.len())];
        let mut stmts = Vec::new();
        let mut vars: Vec<u32> = Vec::new();
        let mut imports: Vec<Id> = Vec::new();
        for &id in lets {
            for o in operands(arena, p, id) {
                match arena.node(o) {
                    Node::Var(vk) if !vars.contains(&vk) => vars.push(vk),
                    _ if (is_trig(o) || def.get(&o).is_some_and(|&(c, _)| c != k))
                        && !imports.contains(&o) =>
                    {
                        imports.push(o);
                    }
                    _ => {}
                }
            }
        }
        vars.sort_unstable();
        for vk in vars {
            let kind = t.vars[vk as usize];
            let ident = var_ident(kind);
            let access = var_access(kind);
            stmts.push(quote! { let #ident = #access; });
        }
        let local = |id: Id| -> TokenStream {
            match def.get(&id) {
                Some(&(_, n)) => {
                    let i = format_ident!("t{}", n);
                    quote!(#i)
                }
                None => base_name(id).unwrap_or_else(|| quote!(0.0)),
            }
        };
        for &o in &imports {
            let i = reg_lit(o);
            let name = local(o);
            stmts.push(quote! { let #name = r[#i]; });
        }
        for &id in lets {
            if absorbed.contains(&id) {
                continue; // emitted inside the sum that is its only use
            }
            let name = local(id);
            let operand = |x: Id| {
                if def.contains_key(&x) || base_name(x).is_some() {
                    Ok(local(x))
                } else {
                    Err(format!("internal: operand {x} has no name"))
                }
            };
            let rhs = match fusion.get(&id) {
                Some(f) => fma_rhs(arena, p, f, &operand)?,
                None => let_rhs(arena, p, id, &operand)?,
            };
            stmts.push(quote! { let #name = #rhs; });
            if reg.contains_key(&id) {
                let i = reg_lit(id);
                stmts.push(quote! { r[#i] = #name; });
            }
            for &(slot, root) in stores_after.get(&id).map(Vec::as_slice).unwrap_or(&[]) {
                let e = if root != id {
                    quote!(-#name)
                } else {
                    name.clone()
                };
                stmts.push(slots[slot].store(&e));
            }
        }
        let m = format_ident!("{}_chunk{}", spec.name, k);
        items.push(quote! {
            mod #m {
                use super::*;
                // Not forced inline: a debug build keeps the chunks apart (short functions for
                // rustc), while an optimized build may merge them back.
                pub(super) fn run(q: &Config, #sig_v r: &mut [f64; #nreg], #(#out_params),*) {
                    #unused
                    #(#stmts)*
                }
            }
        });
        calls.push(quote! { #m::run(q, #call_v &mut r, #(#out_args),*); });
    }
    // Main function: inputs, trigonometry into registers, the chunks, then the outputs.
    let (mut stmts, _) = prologue(t, p);
    stmts.push(quote! { let mut r = [0.0f64; #nreg]; });
    for &id in &order {
        if is_trig(id) {
            let i = reg_lit(id);
            let name = base_name(id).unwrap_or_else(|| quote!(0.0));
            stmts.push(quote! { r[#i] = #name; });
        }
    }
    stmts.extend(output_declarations(spec.outputs));
    for &(slot, root) in &early {
        let o = root_operand(root);
        let x = base_name(o).ok_or_else(|| format!("internal: root {o} has no name"))?;
        let e = if o != root { quote!(-#x) } else { x };
        stmts.push(slots[slot].store(&e));
    }
    stmts.extend(calls);
    let ret = output_arrays(spec.outputs);
    Ok((quote! { #(#stmts)* #ret }, items))
}

fn counts_doc(c: &OpCounts) -> String {
    format!(
        " Operations: {} adds, {} muls, {} negs, {} sin_cos.",
        c.adds, c.muls, c.negs, c.trig
    )
}

/// Emits the module source of one model. `functions` are the six entry points in order.
pub fn emit_module(
    model: &Model,
    t: &Traced,
    functions: &[FunctionSpec<'_>],
    version: &str,
) -> Result<String, String> {
    let programs: Vec<&Program> = functions.iter().map(|f| f.program).collect();
    let (consts, const_items) = constant_table(&t.arena, &programs)?;
    let nj = Literal::usize_unsuffixed(t.nj);
    let nv = Literal::usize_unsuffixed(t.nv);
    let nq_val = if t.floating { 12 + t.nj } else { t.nj };
    let nq = Literal::usize_unsuffixed(nq_val);
    let name = &model.name;
    let coords = &model.coordinates;
    let floating = t.floating;
    let gravity = lit_f64(model.gravity)?;
    let total_mass = lit_f64(model.total_mass())?;
    let config_ty = if floating {
        quote!(crate::FloatingConfig<NJ>)
    } else {
        quote!(crate::FixedConfig<NJ>)
    };
    let mut fns = Vec::new();
    // Every function has a `NAME_portable`: the build target's code (see below).
    let portable_of = |name: &str| {
        (
            format_ident!("{}_portable", name),
            format!(" [`{name}`] for every CPU of the build target."),
        )
    };
    for f in functions {
        if let Some((target, index)) = f.delegate {
            let ident = format_ident!("{}", f.name);
            let target = format_ident!("{}", target);
            let index = syn::Index::from(index);
            let doc1 = f.doc;
            let doc2 = format!(
                " Returns output {} of `{}` (one copy of the code for large models).",
                index.index, target
            );
            let ret = if f.outputs[0] {
                quote!(SMatrix<f64, NV, NV>)
            } else {
                quote!(SVector<f64, NV>)
            };
            let (args, call) = if f.takes_v {
                (quote!(q: &Config, v: &SVector<f64, NV>), quote!(q, v))
            } else {
                (quote!(q: &Config), quote!(q))
            };
            let (portable, doc_portable) = portable_of(f.name);
            let target_portable = format_ident!("{}_portable", target);
            fns.push(quote! {
                #[doc = #doc1]
                #[doc = ""]
                #[doc = #doc2]
                #[inline]
                pub fn #ident(#args) -> #ret {
                    #target(#call).#index
                }
                #[doc = #doc_portable]
                #[doc(hidden)]
                #[inline]
                pub fn #portable(#args) -> #ret {
                    #target_portable(#call).#index
                }
            });
            continue;
        }
        let lets = f.program.lets.len();
        // (cfg attribute, chunked?) variants to emit.
        let variants: Vec<(TokenStream, bool)> = if lets <= CHUNK_LIMIT {
            vec![(quote!(), false)]
        } else if lets <= RELEASE_CHUNK_LIMIT {
            vec![
                (quote!(#[cfg(not(debug_assertions))]), false),
                (quote!(#[cfg(debug_assertions)]), true),
            ]
        } else {
            vec![(quote!(), true)]
        };
        for (cfg, chunk) in variants {
            let (body, chunks) = function_body(t, f, &consts, chunk)?;
            for c in chunks {
                fns.push(quote! { #cfg #c });
            }
            let ident = format_ident!("{}", f.name);
            let doc1 = f.doc;
            let doc2 = counts_doc(&f.program.counts);
            let tys: Vec<TokenStream> = f
                .outputs
                .iter()
                .map(|&m| {
                    if m {
                        quote!(SMatrix<f64, NV, NV>)
                    } else {
                        quote!(SVector<f64, NV>)
                    }
                })
                .collect();
            let ret = if tys.len() == 1 {
                tys[0].clone()
            } else {
                quote!((#(#tys),*))
            };
            let args = if f.takes_v {
                quote!(q: &Config, v: &SVector<f64, NV>)
            } else {
                quote!(q: &Config)
            };
            let allow_unused = if f.takes_v {
                quote!(let _ = (q, v);)
            } else {
                quote!(let _ = q;)
            };
            let call = if f.takes_v { quote!(q, v) } else { quote!(q) };
            let (portable, doc_portable) = portable_of(f.name);
            if chunk {
                // Chunks are calls of their own: one build for every CPU.
                fns.push(quote! {
                    #[doc = #doc1]
                    #[doc = ""]
                    #[doc = #doc2]
                    #cfg
                    #[inline]
                    pub fn #ident(#args) -> #ret {
                        #allow_unused
                        #body
                    }
                    #[doc = #doc_portable]
                    #cfg
                    #[doc(hidden)]
                    #[inline]
                    pub fn #portable(#args) -> #ret {
                        #ident(#call)
                    }
                });
                continue;
            }
            // Straight-line code spills less with AVX-512's 32 vector registers: the body is
            // compiled twice, and the CPU picks at run time (`crate::avx512`).
            let avx = format_ident!("{}_avx512", f.name);
            let doc_avx = format!(
                " [`{}`] compiled for AVX-512F and AVX-512VL (call it only where both exist).",
                f.name
            );
            let doc_dispatch = format!(
                " Runs `{}` where the CPU has AVX-512F and AVX-512VL (`crate::avx512`), else \
                 `{}`: the same bits.",
                avx, portable
            );
            fns.push(quote! {
                #[doc = #doc1]
                #[doc = ""]
                #[doc = #doc2]
                #[doc = ""]
                #[doc = #doc_dispatch]
                #cfg
                #[inline]
                #[allow(unsafe_code)]
                pub fn #ident(#args) -> #ret {
                    #[cfg(aerobat_avx512)]
                    if crate::avx512() {
                        // SAFETY: the function's one requirement is the pair of CPU features
                        // that `crate::avx512()` has detected.
                        return unsafe { #avx(#call) };
                    }
                    #portable(#call)
                }
                #[doc = #doc_avx]
                #cfg
                #[cfg(aerobat_avx512)]
                #[doc(hidden)]
                #[target_feature(enable = "avx512f,avx512vl")]
                pub fn #avx(#args) -> #ret {
                    #portable(#call)
                }
                #[doc = #doc_portable]
                #cfg
                #[doc(hidden)]
                #[inline(always)]
                pub fn #portable(#args) -> #ret {
                    #allow_unused
                    #body
                }
            });
        }
    }
    // Slice adapters for the runtime registry.
    let q_idx: Vec<Literal> = (0..nq_val).map(Literal::usize_unsuffixed).collect();
    let config_from = if floating {
        let r = &q_idx[0..9];
        let p = &q_idx[9..12];
        let th = &q_idx[12..];
        quote! {
            Some(crate::FloatingConfig {
                rotation: crate::nalgebra::Matrix3::new(#(q[#r]),*),
                position: crate::nalgebra::Vector3::new(#(q[#p]),*),
                joints: SVector::from_array_storage(ArrayStorage([[#(q[#th]),*]])),
            })
        }
    } else {
        quote! {
            Some(crate::FixedConfig {
                joints: SVector::from_array_storage(ArrayStorage([[#(q[#q_idx]),*]])),
            })
        }
    };
    let v_idx: Vec<Literal> = (0..t.nv).map(Literal::usize_unsuffixed).collect();
    let doc_mod_const = format!(" Model name, as in its file: `{name}`.");
    let tokens = quote! {
        use crate::nalgebra::{ArrayStorage, SMatrix, SVector};

        #[doc = #doc_mod_const]
        pub const NAME: &str = #name;
        /// Number of joint coordinates.
        pub const NJ: usize = #nj;
        /// Number of generalized velocities.
        pub const NV: usize = #nv;
        /// Length of the flat configuration slice of the registry (`[R_B row-major, p_B, θ]` or `θ`).
        pub const NQ: usize = #nq;
        /// True for a floating base.
        pub const FLOATING: bool = #floating;
        /// Joint coordinate names, in the order of θ.
        pub const COORDINATES: [&str; NJ] = [#(#coords),*];
        /// Gravity magnitude (m/s²) along −e3 of the world.
        pub const GRAVITY: f64 = #gravity;
        /// Total mass of the tree (kg).
        pub const TOTAL_MASS: f64 = #total_mass;
        /// Configuration type of this model.
        pub type Config = #config_ty;

        #const_items

        #(#fns)*

        /// The model as a type, for code generic over [`crate::Dynamics`].
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
        pub struct Model;

        impl crate::Dynamics<NV> for Model {
            type Config = Config;
            const NAME: &'static str = NAME;
            const COORDINATES: &'static [&'static str] = &COORDINATES;
            const FLOATING: bool = FLOATING;
            fn mass_matrix(q: &Config) -> SMatrix<f64, NV, NV> { mass_matrix(q) }
            fn coriolis_matrix(q: &Config, v: &SVector<f64, NV>) -> SMatrix<f64, NV, NV> { coriolis_matrix(q, v) }
            fn gravity(q: &Config) -> SVector<f64, NV> { gravity(q) }
            fn momentum(q: &Config, v: &SVector<f64, NV>) -> SVector<f64, NV> { momentum(q, v) }
            fn observer_vector(q: &Config, v: &SVector<f64, NV>) -> SVector<f64, NV> { observer_vector(q, v) }
            fn bias(q: &Config, v: &SVector<f64, NV>) -> SVector<f64, NV> { bias(q, v) }
            fn mass_coriolis_gravity(q: &Config, v: &SVector<f64, NV>)
                -> (SMatrix<f64, NV, NV>, SMatrix<f64, NV, NV>, SVector<f64, NV>) {
                mass_coriolis_gravity(q, v)
            }
            fn momentum_observer_vector(q: &Config, v: &SVector<f64, NV>)
                -> (SVector<f64, NV>, SVector<f64, NV>) {
                momentum_observer_vector(q, v)
            }
        }

        /// Builds a [`Config`] from the registry's flat layout; None on a wrong length.
        pub fn config_from_slice(q: &[f64]) -> Option<Config> {
            let q: &[f64; NQ] = q.try_into().ok()?;
            #config_from
        }

        /// Builds a velocity vector from a slice; None on a wrong length.
        pub fn velocity_from_slice(v: &[f64]) -> Option<SVector<f64, NV>> {
            let v: &[f64; NV] = v.try_into().ok()?;
            Some(SVector::from_array_storage(ArrayStorage([[#(v[#v_idx]),*]])))
        }

        fn slice_mass_matrix(q: &[f64], out: &mut [f64]) -> bool {
            match config_from_slice(q) {
                Some(c) if out.len() == NV * NV => crate::write_matrix(&mass_matrix(&c), out),
                _ => false,
            }
        }
        fn slice_coriolis_matrix(q: &[f64], v: &[f64], out: &mut [f64]) -> bool {
            match (config_from_slice(q), velocity_from_slice(v)) {
                (Some(c), Some(v)) if out.len() == NV * NV => crate::write_matrix(&coriolis_matrix(&c, &v), out),
                _ => false,
            }
        }
        fn slice_gravity(q: &[f64], out: &mut [f64]) -> bool {
            match config_from_slice(q) {
                Some(c) if out.len() == NV => crate::write_vector(&gravity(&c), out),
                _ => false,
            }
        }
        fn slice_momentum(q: &[f64], v: &[f64], out: &mut [f64]) -> bool {
            match (config_from_slice(q), velocity_from_slice(v)) {
                (Some(c), Some(v)) if out.len() == NV => crate::write_vector(&momentum(&c, &v), out),
                _ => false,
            }
        }
        fn slice_observer_vector(q: &[f64], v: &[f64], out: &mut [f64]) -> bool {
            match (config_from_slice(q), velocity_from_slice(v)) {
                (Some(c), Some(v)) if out.len() == NV => crate::write_vector(&observer_vector(&c, &v), out),
                _ => false,
            }
        }
        fn slice_bias(q: &[f64], v: &[f64], out: &mut [f64]) -> bool {
            match (config_from_slice(q), velocity_from_slice(v)) {
                (Some(c), Some(v)) if out.len() == NV => crate::write_vector(&bias(&c, &v), out),
                _ => false,
            }
        }

        /// This model's entry in the runtime registry ([`crate::models`]).
        pub const ENTRY: crate::ModelEntry = crate::ModelEntry {
            name: NAME,
            floating: FLOATING,
            nj: NJ,
            nv: NV,
            coordinates: &COORDINATES,
            mass_matrix: slice_mass_matrix,
            coriolis_matrix: slice_coriolis_matrix,
            gravity: slice_gravity,
            momentum: slice_momentum,
            observer_vector: slice_observer_vector,
            bias: slice_bias,
        };
    };
    let file: syn::File = syn::parse2(tokens)
        .map_err(|e| format!("generated code for model '{name}' does not parse: {e}"))?;
    let body = prettyplease::unparse(&file);
    let mut header = String::new();
    header.push_str(&format!(
        "// Generated by codegen {version} from model '{name}' ({} base, nj = {}, nv = {}). Do not edit.\n",
        if floating { "floating" } else { "fixed" },
        t.nj,
        t.nv
    ));
    header.push_str("// Operation counts per function (adds, muls, negs, sin_cos; pairs of nodes in two SIMD lanes):\n");
    for f in functions {
        let c = f.program.counts;
        header.push_str(&format!(
            "//   {:<26} {:>6} adds {:>6} muls {:>4} negs {:>3} sin_cos {:>5} lane pairs\n",
            f.name,
            c.adds,
            c.muls,
            c.negs,
            c.trig,
            f.emitted_pairs()
        ));
    }
    header.push('\n');
    Ok(header + &body)
}

/// The return expression built from the output arrays `out0`, `out1`, … (column-major
/// matrices, as nalgebra stores them, and vectors).
fn output_arrays(outputs: &[bool]) -> TokenStream {
    let parts: Vec<TokenStream> = outputs
        .iter()
        .enumerate()
        .map(|(k, &m)| {
            let o = format_ident!("out{}", k);
            if m {
                quote!(SMatrix::from_array_storage(ArrayStorage(#o)))
            } else {
                quote!(SVector::from_array_storage(ArrayStorage([#o])))
            }
        })
        .collect();
    if parts.len() == 1 {
        parts[0].clone()
    } else {
        quote!((#(#parts),*))
    }
}

/// Where one root is stored: output number, and (column, row) of a matrix or the index of a
/// vector.
struct Slot {
    output: usize,
    col: usize,
    row: Option<usize>,
}

impl Slot {
    fn store(&self, e: &TokenStream) -> TokenStream {
        let o = format_ident!("out{}", self.output);
        let c = Literal::usize_unsuffixed(self.col);
        match self.row {
            Some(r) => {
                let r = Literal::usize_unsuffixed(r);
                quote! { #o[#c][#r] = #e; }
            }
            None => quote! { #o[#c] = #e; },
        }
    }
}

/// The slot of every root, in root order (matrices row-major in the roots, stored column-major
/// as nalgebra stores them).
fn output_slots(outputs: &[bool], nv: usize, roots: &[Id]) -> Vec<Slot> {
    let mut slots = Vec::with_capacity(roots.len());
    for (k, &is_matrix) in outputs.iter().enumerate() {
        if is_matrix {
            for r in 0..nv {
                for c in 0..nv {
                    slots.push(Slot {
                        output: k,
                        col: c,
                        row: Some(r),
                    });
                }
            }
        } else {
            for i in 0..nv {
                slots.push(Slot {
                    output: k,
                    col: i,
                    row: None,
                });
            }
        }
    }
    slots
}

/// The sines and cosines of every joint angle in one statement: `crate::sin_cos_n` over all of
/// them, so that the polynomial runs on SIMD lanes (one scalar `sin_cos` for a single angle).
fn trig_statement(t: &Traced, trig_vars: &[u32]) -> TokenStream {
    let th: Vec<_> = trig_vars
        .iter()
        .map(|&k| var_ident(t.vars[k as usize]))
        .collect();
    let s: Vec<_> = trig_vars.iter().map(|k| format_ident!("s{}", k)).collect();
    let c: Vec<_> = trig_vars.iter().map(|k| format_ident!("c{}", k)).collect();
    match trig_vars.len() {
        0 => quote! {},
        1 => quote! { let (#(#s)*, #(#c)*) = crate::sin_cos(#(#th)*); },
        _ => quote! { let ([#(#s),*], [#(#c),*]) = crate::sin_cos_n([#(#th),*]); },
    }
}

/// A product folded into the sum that is its only use: `c + x·y` becomes `crate::fma(x, y, c)`
/// and `c − x·y` becomes `crate::fma(-x, y, c)`.
struct Fusion {
    product: Id,
    subtract: bool,
    addend: Id,
}

/// The fused multiply-adds of a function, by sum. A product qualifies when it is
/// a `let` whose one use is that sum (not an output); each sum absorbs at most one product.
fn fma_fusion(arena: &Arena, p: &Program) -> HashMap<Id, Fusion> {
    let mut uses: HashMap<Id, u32> = HashMap::new();
    for &id in &p.lets {
        for o in operands(arena, p, id) {
            *uses.entry(o).or_default() += 1;
        }
    }
    for &r in &p.roots {
        *uses.entry(r).or_default() += 1;
        if let Node::Neg(y) = arena.node(r)
            && p.folded_neg[r as usize]
        {
            *uses.entry(y).or_default() += 1;
        }
    }
    let is_let: std::collections::HashSet<Id> = p.lets.iter().copied().collect();
    let mut fusion = HashMap::new();
    for &id in &p.lets {
        let Node::Add(a, b) = arena.node(id) else {
            continue;
        };
        for (x, other) in [(b, a), (a, b)] {
            let (m, subtract) = match arena.node(x) {
                Node::Neg(y) if p.folded_neg[x as usize] => (y, true),
                _ => (x, false),
            };
            if matches!(arena.node(m), Node::Mul(..))
                && is_let.contains(&m)
                && uses.get(&m) == Some(&1)
            {
                fusion.insert(
                    id,
                    Fusion {
                        product: m,
                        subtract,
                        addend: other,
                    },
                );
                break;
            }
        }
    }
    fusion
}

/// The right-hand side of a sum with a folded product (see [`Fusion`]).
fn fma_rhs(
    arena: &Arena,
    p: &Program,
    f: &Fusion,
    name: &dyn Fn(Id) -> Result<TokenStream, String>,
) -> Result<TokenStream, String> {
    let Node::Mul(x, y) = arena.node(f.product) else {
        return Err(format!(
            "internal: fused node {} is not a product",
            f.product
        ));
    };
    let (x, y) = (name(x)?, name(y)?);
    let c = match arena.node(f.addend) {
        Node::Neg(z) if p.folded_neg[f.addend as usize] => {
            let z = name(z)?;
            quote!(-#z)
        }
        _ => name(f.addend)?,
    };
    Ok(if f.subtract {
        quote!(crate::fma(-#x, #y, #c))
    } else {
        quote!(crate::fma(#x, #y, #c))
    })
}

/// `let mut outK = …;` for each output: an NV × NV array for a matrix, NV for a vector.
fn output_declarations(outputs: &[bool]) -> Vec<TokenStream> {
    outputs
        .iter()
        .enumerate()
        .map(|(k, &matrix)| {
            let o = format_ident!("out{}", k);
            if matrix {
                quote! { let mut #o = [[0.0f64; NV]; NV]; }
            } else {
                quote! { let mut #o = [0.0f64; NV]; }
            }
        })
        .collect()
}
