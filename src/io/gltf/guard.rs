//! The `gltf` crate's readers assert on (and its accessors unwrap) some malformed data that the
//! loader's checks may not foresee. Every read of a file through the crate — the load itself,
//! the meshes, the clips, a sampled pose — goes through [`contain`], so that a panic there costs
//! the file that part, never the process.

use std::cell::Cell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Once;

thread_local! {
    /// How many [`contain`] calls are running on this thread: their panics are expected and
    /// handled, so the panic hook stays silent for them.
    static CONTAINED: Cell<u32> = const { Cell::new(0) };
}

/// Wraps the panic hook once so that a contained panic prints nothing (the caller turns it into
/// an error or a warning of its own); every other panic reaches the hook as before.
fn quiet_contained_panics() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if CONTAINED.with(Cell::get) == 0 {
                previous(info);
            }
        }));
    });
}

/// A panic of the `gltf` crate caught by the module's guard, with its message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("malformed data (panic: {0})")]
pub struct Panicked(pub String);

/// Runs `f`, turning a panic in it into [`Panicked`].
pub(crate) fn contain<T>(f: impl FnOnce() -> T) -> Result<T, Panicked> {
    quiet_contained_panics();
    CONTAINED.with(|c| c.set(c.get() + 1));
    let result = catch_unwind(AssertUnwindSafe(f));
    CONTAINED.with(|c| c.set(c.get() - 1));
    result.map_err(|payload| {
        Panicked(
            payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into()),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_an_error_with_its_message() {
        assert_eq!(contain(|| 7), Ok(7));
        let e = contain(|| -> u8 { panic!("index out of range: {}", 3) });
        assert_eq!(e, Err(Panicked("index out of range: 3".into())));
        assert_eq!(
            contain(|| -> u8 { panic!("static") }),
            Err(Panicked("static".into()))
        );
    }
}
