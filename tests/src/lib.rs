//! svrf's cross-crate tests live in `tests/tests/`: the redesign's pins
//! (`pinned_before_redesign.rs`: the same seed gives bit-identical fit and
//! adversarial checkpoints, and a pre-redesign checkpoint still loads,
//! renders and resumes) and a user's run from dataset to metrics
//! (`dataset_fit_render_eval.rs`). Their data: `tests/data/`.

use std::sync::{RwLock, RwLockReadGuard};

/// `autodiff::kernels::set_reference` is process-wide, and one test binary
/// runs its tests side by side in one process. A test that flips it calls
/// [`with_reference_kernels`]; a test whose bits depend on the default
/// kernels holds [`default_kernels`] while it computes.
static KERNEL_SWITCH: RwLock<()> = RwLock::new(());

/// Holds the default kernels in place (shared with other such tests).
pub fn default_kernels() -> RwLockReadGuard<'static, ()> {
    KERNEL_SWITCH.read().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Runs `f` under the reference kernels, with no default-kernel test
/// running, and puts the default kernels back even if `f` panics.
pub fn with_reference_kernels<T>(f: impl FnOnce() -> T) -> T {
    struct Restore;
    impl Drop for Restore {
        fn drop(&mut self) {
            autodiff::kernels::set_reference(false);
        }
    }
    let _exclusive = KERNEL_SWITCH.write().unwrap_or_else(|poisoned| poisoned.into_inner());
    let _restore = Restore;
    autodiff::kernels::set_reference(true);
    f()
}
