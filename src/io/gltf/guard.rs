//! The `gltf` crate's readers assert on (and its accessors unwrap) some malformed data that the
//! loader's checks may not foresee. Every read of a file through the crate — the load itself,
//! the meshes, the clips, a sampled pose — goes through [`contain`], so that a panic there costs
//! the file that part, never the process.

use std::panic::{catch_unwind, AssertUnwindSafe};

/// A panic of the `gltf` crate caught by the module's guard, with its message.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("malformed data (panic: {0})")]
pub struct Panicked(pub String);

/// Runs `f`, turning a panic in it into [`Panicked`].
pub(crate) fn contain<T>(f: impl FnOnce() -> T) -> Result<T, Panicked> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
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
