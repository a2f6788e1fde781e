//! Dead-branch folding on a specialised naga module.
//!
//! Once the override constants are evaluated (`process_overrides`), every `if (FRICTION)` or
//! `if (N_WALLS > 0u && ...)` of a kernel has a condition that is a constant of the module. This
//! pass replaces each such `if` by the block it takes, so that what an absent effect would have
//! read or written is gone from the IR, and naga's usage analysis (and `compact`) can show it.
//! It is what any optimising driver does to the same SPIR-V; doing it here makes the claim
//! "an effect that is off costs nothing" checkable without a GPU (tests/variants.rs).
//!
//! WGSL `a && b` is short-circuiting: naga lowers it to an unnamed local, stored in both arms of
//! an `if (a)`, then loaded. The pass follows those temporaries through a block in program order
//! so that `ENERGY && update` with ENERGY = false folds as well.

use std::collections::{HashMap, HashSet};

use naga::{
    BinaryOperator, Block, Expression, Function, Handle, Literal, LocalVariable, Module, Statement, UnaryOperator,
};

/// Folds every constant-condition `if` in the module's functions and entry points; returns how
/// many it folded.
pub fn fold_constant_branches(module: &mut Module) -> usize {
    let mut folded = 0;
    let consts = ConstView::of(module);
    for (_, f) in module.functions.iter_mut() {
        folded += fold_function(f, &consts);
    }
    for ep in module.entry_points.iter_mut() {
        folded += fold_function(&mut ep.function, &consts);
    }
    folded
}

/// The boolean values of the module's constants (what the overrides became).
struct ConstView(HashMap<Handle<naga::Constant>, bool>);

impl ConstView {
    fn of(module: &Module) -> Self {
        let mut m = HashMap::new();
        for (h, c) in module.constants.iter() {
            if let Expression::Literal(Literal::Bool(b)) = module.global_expressions[c.init] {
                m.insert(h, b);
            }
        }
        ConstView(m)
    }
}

struct Folder<'a> {
    f_exprs: &'a naga::Arena<Expression>,
    locals: &'a naga::Arena<LocalVariable>,
    consts: &'a ConstView,
    /// short-circuit temporaries whose value is known at this point of the block
    known: HashMap<Handle<LocalVariable>, bool>,
    folded: usize,
}

fn fold_function(f: &mut Function, consts: &ConstView) -> usize {
    let mut body = std::mem::take(&mut f.body);
    let before = emitted(&body);
    let mut folder =
        Folder { f_exprs: &f.expressions, locals: &f.local_variables, consts, known: HashMap::new(), folded: 0 };
    body = folder.block(body);
    let n = folder.folded;
    // `compact` keeps every named expression (a `let`) alive: forget the names of those that
    // were only evaluated in a branch that is gone, or their loads would still count as uses
    let after = emitted(&body);
    f.named_expressions.retain(|h, _| !before.contains(h) || after.contains(h));
    f.body = body;
    n
}

/// Every expression a block (and its nested blocks) evaluates.
fn emitted(block: &Block) -> HashSet<Handle<Expression>> {
    let mut set = HashSet::new();
    let mut walk = vec![block];
    while let Some(b) = walk.pop() {
        for stmt in b.iter() {
            match stmt {
                Statement::Emit(r) => set.extend(r.clone()),
                // a call's result is made by its statement, not emitted: `let h = f(..)` in a
                // branch that is gone must lose its name too, or compact keeps a result of a
                // function it has dropped
                Statement::Call { result: Some(r), .. } => {
                    set.insert(*r);
                }
                Statement::Block(b) => walk.push(b),
                Statement::If { accept, reject, .. } => walk.extend([accept, reject]),
                Statement::Loop { body, continuing, .. } => walk.extend([body, continuing]),
                Statement::Switch { cases, .. } => walk.extend(cases.iter().map(|c| &c.body)),
                _ => {}
            }
        }
    }
    set
}

impl Folder<'_> {
    fn value(&self, e: Handle<Expression>) -> Option<bool> {
        match self.f_exprs[e] {
            Expression::Literal(Literal::Bool(b)) => Some(b),
            Expression::Constant(c) => self.consts.0.get(&c).copied(),
            Expression::Unary { op: UnaryOperator::LogicalNot, expr } => self.value(expr).map(|b| !b),
            Expression::Binary { op: BinaryOperator::LogicalAnd, left, right } => {
                match (self.value(left), self.value(right)) {
                    (Some(false), _) | (_, Some(false)) => Some(false),
                    (Some(true), Some(true)) => Some(true),
                    _ => None,
                }
            }
            Expression::Binary { op: BinaryOperator::LogicalOr, left, right } => {
                match (self.value(left), self.value(right)) {
                    (Some(true), _) | (_, Some(true)) => Some(true),
                    (Some(false), Some(false)) => Some(false),
                    _ => None,
                }
            }
            Expression::Load { pointer } => match self.f_exprs[pointer] {
                Expression::LocalVariable(v) => self.known.get(&v).copied(),
                _ => None,
            },
            _ => None,
        }
    }

    /// The unnamed local a store writes, if any (naga's short-circuit temporaries have no name).
    fn temp_of(&self, pointer: Handle<Expression>) -> Option<Handle<LocalVariable>> {
        match self.f_exprs[pointer] {
            Expression::LocalVariable(v) if self.locals[v].name.is_none() => Some(v),
            _ => None,
        }
    }

    fn block(&mut self, block: Block) -> Block {
        let mut out = Block::with_capacity(block.len());
        for (stmt, span) in block.span_into_iter() {
            match stmt {
                Statement::If { condition, accept, reject } => match self.value(condition) {
                    Some(taken) => {
                        self.folded += 1;
                        let b = self.block(if taken { accept } else { reject });
                        out.push(Statement::Block(b), span);
                    }
                    None => {
                        let accept = self.nested(accept);
                        let reject = self.nested(reject);
                        out.push(Statement::If { condition, accept, reject }, span);
                    }
                },
                Statement::Block(b) => {
                    let b = self.block(b);
                    out.push(Statement::Block(b), span);
                }
                Statement::Loop { body, continuing, break_if } => {
                    // a loop runs its body many times: nothing known survives into or out of it
                    self.known.clear();
                    let body = self.nested(body);
                    let continuing = self.nested(continuing);
                    self.known.clear();
                    out.push(Statement::Loop { body, continuing, break_if }, span);
                }
                Statement::Switch { selector, cases } => {
                    let cases =
                        cases.into_iter().map(|c| naga::SwitchCase { body: self.nested(c.body), ..c }).collect();
                    out.push(Statement::Switch { selector, cases }, span);
                }
                Statement::Store { pointer, value } => {
                    if let Some(v) = self.temp_of(pointer) {
                        match self.value(value) {
                            Some(b) => self.known.insert(v, b),
                            None => self.known.remove(&v),
                        };
                    }
                    out.push(Statement::Store { pointer, value }, span);
                }
                other => out.push(other, span),
            }
            // what follows a return, break or continue (now that a branch folded into one) never runs
            if out.last().is_some_and(terminates) {
                break;
            }
        }
        out
    }

    /// A block that may or may not run: fold inside it, then forget what it stored.
    fn nested(&mut self, block: Block) -> Block {
        let before = self.known.clone();
        let b = self.block(block);
        let mut after = before;
        // a temporary stored in a branch that may not run has no known value after it
        for v in stored_temps(&b, self) {
            after.remove(&v);
        }
        self.known = after;
        b
    }
}

/// A statement after which the rest of its block never runs.
fn terminates(s: &Statement) -> bool {
    match s {
        Statement::Return { .. } | Statement::Kill | Statement::Break | Statement::Continue => true,
        Statement::Block(b) => b.last().is_some_and(terminates),
        _ => false,
    }
}

fn stored_temps(block: &Block, f: &Folder) -> Vec<Handle<LocalVariable>> {
    let mut v = Vec::new();
    for stmt in block.iter() {
        match stmt {
            Statement::Store { pointer, .. } => v.extend(f.temp_of(*pointer)),
            Statement::Block(b) => v.extend(stored_temps(b, f)),
            Statement::If { accept, reject, .. } => {
                v.extend(stored_temps(accept, f));
                v.extend(stored_temps(reject, f));
            }
            Statement::Loop { body, continuing, .. } => {
                v.extend(stored_temps(body, f));
                v.extend(stored_temps(continuing, f));
            }
            Statement::Switch { cases, .. } => cases.iter().for_each(|c| v.extend(stored_temps(&c.body, f))),
            _ => {}
        }
    }
    v
}
