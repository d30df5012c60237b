//! Solvers on rigs built in code: invariants, priorities, the direction methods.
//! One test binary; its modules share `tests/common`.

#[path = "../common/mod.rs"]
mod common;

mod direction_methods;
mod mimic;
mod priorities;
mod solver_properties;
