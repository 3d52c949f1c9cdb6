//! Finds the branches and loop bounds of a kernel that depend on uniform-buffer values alone.
//!
//! Mesa 22.x's lavapipe looks, in every compute kernel of more than 100 SSA values, for `if`
//! conditions and loop terminators computed from uniform-buffer words at constant offsets
//! (and constants, and a loop's induction variable). It then inlines the bound buffer's
//! values into the kernel and compiles it again at *every* dispatch
//! (`update_inline_shader_state`): 1-2 ms a dispatch with Mesa's on-disk shader cache warm,
//! 25-140 ms without it, whatever the dispatch's size (BENCHMARKS.md, "Kernels lavapipe
//! compiled at every dispatch"). Kernels therefore `select` on such values, or compile the case
//! in with an `override`; `tests/shaders.rs` holds every kernel to that with [`find`].
//!
//! The analysis is naga's IR, followed into every function an entry point calls with what
//! each argument depends on. An expression is constant (literals, constants, overrides),
//! uniform (constants and loads from `var<uniform>` at constant indices, and nothing else) or
//! varying (anything that reads a builtin, a storage buffer, a variable or an atomic). Only
//! uniform conditions are reported: constant ones fold away before lavapipe looks. In a loop
//! terminator (an `if` whose one arm is a lone `break`, at the top of a loop's body, or
//! `break if`) a function variable counts as what is stored to it, its own value counting as
//! constant: an induction variable is constant there, as lavapipe admits induction variables,
//! and a copy of a uniform is uniform. WGSL's `a && b` and
//! `a || b` are branches on `a` (naga lowers them to an `if`); `a & b` is not.

use std::collections::HashMap;

use naga::{AddressSpace, Block, Expression, Function, Handle, LocalVariable, Module, Statement};

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Class {
    Constant,
    Uniform,
    Varying,
}

/// A branch on uniform values alone: the function it is in and its line in `source`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UniformBranch {
    pub function: String,
    pub line: u32,
    pub text: String,
}

/// Every uniform-only branch and loop bound reachable from entry point `entry` of `module`,
/// parsed from `source`.
pub fn find(module: &Module, source: &str, entry: &str) -> Vec<UniformBranch> {
    let entry_point = module
        .entry_points
        .iter()
        .find(|e| e.name == entry)
        .unwrap_or_else(|| panic!("no entry point {entry}"));
    let mut analysis = Analysis {
        module,
        source,
        found: Vec::new(),
        returns: HashMap::new(),
    };
    let arguments = vec![Class::Varying; entry_point.function.arguments.len()];
    analysis.function(&entry_point.function, &arguments);
    analysis.found.sort_by_key(|b| b.line);
    analysis.found.dedup();
    analysis.found
}

struct Analysis<'a> {
    module: &'a Module,
    source: &'a str,
    found: Vec<UniformBranch>,
    /// What a function's return value depends on, per argument classes.
    returns: HashMap<(Handle<Function>, Vec<Class>), Class>,
}

struct Scope<'f> {
    function: &'f Function,
    arguments: Vec<Class>,
    /// What is stored to each function variable (loads of variables counting as their own
    /// class so far), for loop terminators.
    locals: HashMap<Handle<LocalVariable>, Class>,
    call_results: HashMap<Handle<Expression>, Class>,
    returned: Class,
}

impl<'a> Analysis<'a> {
    fn function(&mut self, function: &'a Function, arguments: &[Class]) -> Class {
        let mut scope = Scope {
            function,
            arguments: arguments.to_vec(),
            locals: HashMap::new(),
            call_results: HashMap::new(),
            returned: Class::Constant,
        };
        // A few rounds carry copies of copies.
        for _ in 0..3 {
            let mut locals = HashMap::new();
            for (variable, local) in function.local_variables.iter() {
                let init = local
                    .init
                    .map_or(Class::Constant, |e| classify(self.module, &scope, e, true));
                locals.insert(variable, init);
            }
            stores(self.module, &scope, &function.body, &mut locals);
            scope.locals = locals;
        }
        self.block(&mut scope, &function.body, false);
        scope.returned
    }

    fn block(&mut self, scope: &mut Scope<'a>, block: &'a Block, loop_top: bool) {
        for (statement, span) in block.span_iter() {
            match statement {
                Statement::If {
                    condition,
                    accept,
                    reject,
                } => {
                    let terminator = loop_top && (is_break(accept) || is_break(reject));
                    self.check(scope, *condition, terminator, *span);
                    self.block(scope, accept, false);
                    self.block(scope, reject, false);
                }
                Statement::Switch { selector, cases } => {
                    self.check(scope, *selector, false, *span);
                    for case in cases {
                        self.block(scope, &case.body, false);
                    }
                }
                Statement::Loop {
                    body,
                    continuing,
                    break_if,
                } => {
                    self.block(scope, body, true);
                    self.block(scope, continuing, false);
                    if let Some(condition) = break_if {
                        self.check(scope, *condition, true, *span);
                    }
                }
                // A `for` or `while` loop's own body is a block at the top of the loop's.
                Statement::Block(inner) => self.block(scope, inner, loop_top),
                Statement::Call {
                    function,
                    arguments,
                    result,
                } => {
                    let classes: Vec<Class> = arguments
                        .iter()
                        .map(|&a| classify(self.module, scope, a, false))
                        .collect();
                    let key = (*function, classes.clone());
                    let returned = match self.returns.get(&key) {
                        Some(&class) => class,
                        None => {
                            let module = self.module;
                            let class = self.function(&module.functions[*function], &classes);
                            self.returns.insert(key, class);
                            class
                        }
                    };
                    if let Some(result) = result {
                        scope.call_results.insert(*result, returned);
                    }
                }
                Statement::Return { value: Some(value) } => {
                    let class = classify(self.module, scope, *value, false);
                    scope.returned = scope.returned.max(class);
                }
                _ => {}
            }
        }
    }

    fn check(
        &mut self,
        scope: &Scope<'a>,
        condition: Handle<Expression>,
        terminator: bool,
        span: naga::Span,
    ) {
        if classify(self.module, scope, condition, terminator) == Class::Uniform {
            let location = span.location(self.source);
            let text = self
                .source
                .lines()
                .nth(location.line_number as usize - 1)
                .unwrap_or("")
                .trim()
                .to_string();
            self.found.push(UniformBranch {
                function: scope.function.name.clone().unwrap_or_default(),
                line: location.line_number,
                text,
            });
        }
    }
}

/// Joins into `locals` the class of every value `block` stores to a function variable
/// (whole or in part).
fn stores(
    module: &Module,
    scope: &Scope,
    block: &Block,
    locals: &mut HashMap<Handle<LocalVariable>, Class>,
) {
    for statement in block.iter() {
        match statement {
            Statement::Store { pointer, value } => {
                if let Some(variable) = local_root(scope.function, *pointer) {
                    let class = classify(module, scope, *value, true);
                    let entry = locals.entry(variable).or_insert(Class::Constant);
                    *entry = (*entry).max(class);
                }
            }
            Statement::Block(inner) => stores(module, scope, inner, locals),
            Statement::If { accept, reject, .. } => {
                stores(module, scope, accept, locals);
                stores(module, scope, reject, locals);
            }
            Statement::Switch { cases, .. } => {
                for case in cases {
                    stores(module, scope, &case.body, locals);
                }
            }
            Statement::Loop {
                body, continuing, ..
            } => {
                stores(module, scope, body, locals);
                stores(module, scope, continuing, locals);
            }
            // Results of calls and atomics stored through pointers: anything.
            Statement::Call { arguments, .. } => {
                for &a in arguments {
                    if let Some(variable) = local_root(scope.function, a) {
                        locals.insert(variable, Class::Varying);
                    }
                }
            }
            _ => {}
        }
    }
}

/// The function variable `pointer` points into, if any.
fn local_root(function: &Function, pointer: Handle<Expression>) -> Option<Handle<LocalVariable>> {
    match &function.expressions[pointer] {
        Expression::LocalVariable(variable) => Some(*variable),
        Expression::Access { base, .. } | Expression::AccessIndex { base, .. } => {
            local_root(function, *base)
        }
        _ => None,
    }
}

fn is_break(block: &Block) -> bool {
    matches!(
        block.iter().collect::<Vec<_>>().as_slice(),
        [Statement::Break]
    )
}

/// What expression `e` depends on; in a loop `terminator`, function variables count as
/// constant (induction variables).
fn classify(module: &Module, scope: &Scope, e: Handle<Expression>, terminator: bool) -> Class {
    let of = |e: Handle<Expression>| classify(module, scope, e, terminator);
    let all =
        |es: &[Handle<Expression>]| es.iter().map(|&e| of(e)).max().unwrap_or(Class::Constant);
    match &scope.function.expressions[e] {
        Expression::Literal(_)
        | Expression::Constant(_)
        | Expression::Override(_)
        | Expression::ZeroValue(_) => Class::Constant,
        Expression::GlobalVariable(g) => match module.global_variables[*g].space {
            AddressSpace::Uniform => Class::Uniform,
            _ => Class::Varying,
        },
        Expression::LocalVariable(variable) if terminator => scope
            .locals
            .get(variable)
            .copied()
            .unwrap_or(Class::Constant),
        Expression::FunctionArgument(i) => scope.arguments[*i as usize],
        Expression::CallResult(_) => scope
            .call_results
            .get(&e)
            .copied()
            .unwrap_or(Class::Varying),
        Expression::Load { pointer } => of(*pointer),
        Expression::AccessIndex { base, .. } => of(*base),
        // lavapipe inlines only words at constant offsets.
        Expression::Access { base, index } => match of(*index) {
            Class::Constant => of(*base),
            _ => Class::Varying,
        },
        Expression::Compose { components, .. } => all(components),
        Expression::Splat { value, .. } => of(*value),
        Expression::Swizzle { vector, .. } => of(*vector),
        Expression::Unary { expr, .. } => of(*expr),
        Expression::As { expr, .. } => of(*expr),
        Expression::Binary { left, right, .. } => all(&[*left, *right]),
        Expression::Select {
            condition,
            accept,
            reject,
        } => all(&[*condition, *accept, *reject]),
        Expression::Relational { argument, .. } => of(*argument),
        Expression::Math {
            arg,
            arg1,
            arg2,
            arg3,
            ..
        } => {
            let mut args = vec![*arg];
            args.extend([arg1, arg2, arg3].into_iter().flatten().copied());
            all(&args)
        }
        _ => Class::Varying,
    }
}
