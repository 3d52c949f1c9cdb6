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
//! terminator (an `if` whose one arm is a lone `break`, or `break if`) a function variable
//! counts as constant, as lavapipe admits induction variables there. WGSL's `a && b` and
//! `a || b` are branches on `a` (naga lowers them to an `if`); `a & b` is not.

use std::collections::HashMap;

use naga::{AddressSpace, Block, Expression, Function, Handle, Module, Statement};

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
    call_results: HashMap<Handle<Expression>, Class>,
    returned: Class,
}

impl<'a> Analysis<'a> {
    fn function(&mut self, function: &'a Function, arguments: &[Class]) -> Class {
        let mut scope = Scope {
            function,
            arguments: arguments.to_vec(),
            call_results: HashMap::new(),
            returned: Class::Constant,
        };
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
                Statement::Block(inner) => self.block(scope, inner, false),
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
        Expression::LocalVariable(_) if terminator => Class::Constant,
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
