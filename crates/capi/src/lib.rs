#![cfg_attr(not(feature = "std"), no_std)]
#![doc = include_str!("../README.md")]

mod error;
mod ffi;
mod handle;
mod types;

pub use error::AntislipStatus;
pub use ffi::*;
pub use types::*;

/// The `no_std` build's panic handler (feature `panic-handler`, for a
/// staticlib linked into C firmware): it never returns. The embedded
/// build is panic = abort — the core crates do not panic on any input
/// (their updates are infallible; the configuration is validated at
/// create), so a panic is a bug, and there is no unwinding runtime on the
/// target to carry it back to C; the unit stops (a watchdog resets the
/// controller) instead of running on with a broken state.
#[cfg(all(not(feature = "std"), feature = "panic-handler", not(test)))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo<'_>) -> ! {
    loop {
        core::hint::spin_loop();
    }
}
