//! Error codes, their messages and the last error's message.

use core::ffi::c_char;
use core::fmt;

/// What a call of the C ABI did: `ANTISLIP_STATUS_OK` (0), or why it did
/// nothing. A failed call leaves its outputs and the handle unchanged
/// (except `ANTISLIP_STATUS_PANICKED`, which poisons the handle).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AntislipStatus {
    /// Success.
    Ok = 0,
    /// A pointer argument was NULL.
    NullPointer = 1,
    /// A config struct's `struct_size` is not the `sizeof` this library
    /// was built with (fill it with its `*_config_default` function).
    StructSize = 2,
    /// The configuration was refused: a parameter out of its range or two
    /// that do not fit together (the message names the key and the range).
    InvalidConfig = 3,
    /// An enumerated field holds no known value, or an axle index is out of
    /// range.
    InvalidArgument = 4,
    /// A scenario TOML text was refused (the message names the line and the
    /// key), or it is not UTF-8.
    Scenario = 5,
    /// The memory given to `*_init` is too small or misaligned (see
    /// `*_size` and `*_align`).
    Memory = 6,
    /// The library panicked (a bug): the call did nothing that can be
    /// trusted and the handle is poisoned until `*_reset`.
    Panicked = 7,
    /// There is no output to read yet: the handle was not updated since it
    /// was created or reset.
    NotUpdated = 8,
    /// An earlier call on this handle panicked; `*_reset` clears it.
    Poisoned = 9,
}

impl AntislipStatus {
    /// Every status, in code order.
    pub const ALL: [Self; 10] = [
        Self::Ok,
        Self::NullPointer,
        Self::StructSize,
        Self::InvalidConfig,
        Self::InvalidArgument,
        Self::Scenario,
        Self::Memory,
        Self::Panicked,
        Self::NotUpdated,
        Self::Poisoned,
    ];

    /// The status of a code, if it is one.
    pub fn from_code(code: i32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| *s as i32 == code)
    }

    /// A one-line description, NUL-terminated for C.
    pub fn message(self) -> &'static core::ffi::CStr {
        match self {
            Self::Ok => c"ok",
            Self::NullPointer => c"a pointer argument was NULL",
            Self::StructSize => {
                c"a config struct's struct_size does not match this library (fill it with its *_config_default function)"
            }
            Self::InvalidConfig => c"the configuration was refused (a parameter out of range)",
            Self::InvalidArgument => {
                c"an enumerated field holds no known value, or an axle index is out of range"
            }
            Self::Scenario => c"the scenario TOML text was refused",
            Self::Memory => c"the memory given to *_init is too small or misaligned",
            Self::Panicked => c"the library panicked (a bug); the handle is poisoned until reset",
            Self::NotUpdated => c"no output yet: the handle was not updated since create or reset",
            Self::Poisoned => c"an earlier call on this handle panicked; reset it",
        }
    }
}

/// A failed call: its status and, on the host, the message that names the
/// parameter.
#[derive(Debug)]
pub(crate) struct Error {
    pub(crate) status: AntislipStatus,
    #[cfg(feature = "std")]
    message: Option<std::string::String>,
}

impl Error {
    pub(crate) fn new(status: AntislipStatus) -> Self {
        Self {
            status,
            #[cfg(feature = "std")]
            message: None,
        }
    }

    /// This error with a detailed message (kept on the host; the `no_std`
    /// build has only the status's own message).
    #[cfg_attr(not(feature = "std"), allow(unused_variables, unused_mut))]
    pub(crate) fn with(mut self, message: fmt::Arguments<'_>) -> Self {
        #[cfg(feature = "std")]
        {
            self.message = Some(std::fmt::format(message));
        }
        self
    }
}

#[cfg(feature = "std")]
std::thread_local! {
    static LAST: core::cell::RefCell<std::ffi::CString> =
        core::cell::RefCell::new(std::ffi::CString::from(c"ok"));
}

#[cfg(not(feature = "std"))]
static LAST_STATUS: core::sync::atomic::AtomicI32 = core::sync::atomic::AtomicI32::new(0);

/// Keeps `error` as the last error (this thread's, on the host).
pub(crate) fn record(error: &Error) {
    #[cfg(feature = "std")]
    {
        let text = match &error.message {
            Some(m) => std::format!("{}: {m}", error.status.message().to_string_lossy()),
            None => error.status.message().to_string_lossy().into_owned(),
        };
        let c = std::ffi::CString::new(text.replace('\0', " ")).unwrap_or_default();
        LAST.with(|last| *last.borrow_mut() = c);
    }
    #[cfg(not(feature = "std"))]
    LAST_STATUS.store(error.status as i32, core::sync::atomic::Ordering::Relaxed);
}

/// The last error's message, valid until the next failing call on this
/// thread (host) or for ever (`no_std`: the status's static message).
pub(crate) fn last_message() -> *const c_char {
    #[cfg(feature = "std")]
    {
        LAST.with(|last| last.borrow().as_ptr())
    }
    #[cfg(not(feature = "std"))]
    {
        let code = LAST_STATUS.load(core::sync::atomic::Ordering::Relaxed);
        AntislipStatus::from_code(code)
            .unwrap_or(AntislipStatus::Ok)
            .message()
            .as_ptr()
    }
}

/// Runs one entry point's body: on the host inside `catch_unwind` (a panic
/// becomes `ANTISLIP_STATUS_PANICKED`, never an unwind into C); in the
/// `no_std` build directly (panic = abort: the panic handler never
/// returns).
pub(crate) fn guard(body: impl FnOnce() -> Result<(), Error>) -> AntislipStatus {
    #[cfg(feature = "std")]
    let result = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .copied()
                .or_else(|| {
                    payload
                        .downcast_ref::<std::string::String>()
                        .map(|s| s.as_str())
                })
                .unwrap_or("(no message)");
            Err(Error::new(AntislipStatus::Panicked).with(format_args!("{what}")))
        }
    };
    #[cfg(not(feature = "std"))]
    let result = body();
    match result {
        Ok(()) => AntislipStatus::Ok,
        Err(error) => {
            record(&error);
            error.status
        }
    }
}

#[cfg(all(test, feature = "std"))]
#[allow(unsafe_code)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_a_status_not_an_unwind() {
        let status = guard(|| panic!("boom {}", 7));
        assert_eq!(status, AntislipStatus::Panicked);
        // SAFETY: the thread's NUL-terminated last message.
        let message = unsafe { core::ffi::CStr::from_ptr(last_message()) };
        let message = message.to_string_lossy();
        assert!(
            message.contains("panicked") && message.contains("boom 7"),
            "{message}"
        );
        // A success leaves the last error as it was.
        assert_eq!(guard(|| Ok(())), AntislipStatus::Ok);
        // SAFETY: as above.
        let again = unsafe { core::ffi::CStr::from_ptr(last_message()) };
        assert_eq!(again.to_string_lossy(), message);
    }

    #[test]
    fn every_code_round_trips() {
        for (k, s) in AntislipStatus::ALL.into_iter().enumerate() {
            assert_eq!(s as i32, k as i32);
            assert_eq!(AntislipStatus::from_code(k as i32), Some(s));
        }
        assert_eq!(AntislipStatus::from_code(-1), None);
        assert_eq!(AntislipStatus::from_code(10), None);
    }
}
