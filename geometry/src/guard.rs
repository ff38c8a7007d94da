//! Third-party readers that panic on malformed files. Fuzzing found two:
//! `tobj` on a colour line of an MTL file with fewer than three numbers, and
//! `gltf` on a primitive whose attribute names an accessor that does not
//! exist. [`guarded`] turns such a panic into an error, and keeps its
//! message off the user's terminal (the panic hook stays quiet for the
//! thread inside it; every other panic prints as before).

use std::cell::Cell;
use std::panic::AssertUnwindSafe;
use std::sync::Once;

thread_local! {
    static QUIET: Cell<bool> = const { Cell::new(false) };
}

static HOOK: Once = Once::new();

/// Runs `read`; a panic inside it becomes `Err` with the panic's message.
pub fn guarded<T>(read: impl FnOnce() -> T) -> Result<T, String> {
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info)
            }
        }));
    });
    let was = QUIET.with(|q| q.replace(true));
    let result = std::panic::catch_unwind(AssertUnwindSafe(read));
    QUIET.with(|q| q.set(was));
    result.map_err(|payload| {
        payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic without a message".into())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_inside_becomes_an_error_and_a_value_passes_through() {
        assert_eq!(guarded(|| 7), Ok(7));
        let err = guarded(|| -> u8 { panic!("index 3 out of range") }).unwrap_err();
        assert!(err.contains("index 3"), "{err}");
        // Nested: the inner guard leaves the outer one quiet.
        assert_eq!(guarded(|| guarded(|| -> u8 { panic!("inner") }).is_err()), Ok(true));
    }
}
