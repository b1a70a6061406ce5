//! The fmi2 C functions (FMI 2.0, co-simulation): raw pointers from the
//! importer checked and turned into calls on a safe [`Instance`]. Every
//! entry point runs under `catch_unwind`: a panic never crosses the C
//! boundary (it becomes fmi2Fatal with a logged message). The functions
//! the FMU does not support (FMU state, directional derivatives, input
//! derivatives, asynchronous steps) return fmi2Error and log why.
#![allow(unsafe_code)] // the C ABI: this module only
#![allow(clippy::missing_safety_doc)] // the FMI 2.0 standard states each contract

use std::ffi::{CStr, CString, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::instance::{Fallible, Instance, Mode};
use crate::{CONFIG_FILE, FmuConfig, SCENARIO_FILE};

type Status = c_int;
const OK: Status = 0;
const WARNING: Status = 1;
const DISCARD: Status = 2;
const ERROR: Status = 3;
const FATAL: Status = 4;

/// fmi2CallbackLogger: printf-like, variadic.
type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...);

/// fmi2CallbackFunctions.
#[repr(C)]
pub struct CallbackFunctions {
    logger: Option<Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

/// What an fmi2Component points to.
pub struct Component {
    instance: Instance,
    name: CString,
    logger: Option<Logger>,
    environment: *mut c_void,
    logging_on: bool,
    /// The strings fmi2GetString returned last (valid until the next call).
    strings: Vec<CString>,
}

/// A C string for the logger: without NUL and without '%' (the logger
/// reads the message as a printf format).
fn c_text(s: &str) -> CString {
    CString::new(s.replace('%', " percent").replace('\0', " ")).unwrap_or_default()
}

fn log_to(
    logger: Option<Logger>,
    environment: *mut c_void,
    name: &CStr,
    status: Status,
    message: &str,
) {
    if let Some(logger) = logger {
        let category = if status >= ERROR {
            c"logStatusError"
        } else {
            c"logAll"
        };
        let message = c_text(message);
        // SAFETY: the importer's logger, called as FMI 2.0 defines it
        // (the message has no conversion specifiers).
        unsafe {
            logger(
                environment,
                name.as_ptr(),
                status,
                category.as_ptr(),
                message.as_ptr(),
            );
        }
    }
}

impl Component {
    fn log(&self, status: Status, message: &str) {
        if status >= WARNING || self.logging_on {
            log_to(self.logger, self.environment, &self.name, status, message);
        }
    }

    /// `r` as a status; an error is logged and moves the instance to its
    /// error state.
    fn status(&mut self, function: &str, r: Fallible) -> Status {
        match r {
            Ok(()) => OK,
            Err(e) => {
                self.log(ERROR, &format!("{function}: {e}"));
                self.instance.mode = Mode::Error;
                ERROR
            }
        }
    }
}

/// Runs `f` on the component behind `c`, catching panics.
unsafe fn with(c: *mut c_void, function: &str, f: impl FnOnce(&mut Component) -> Status) -> Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: a non-null fmi2Component is one fmi2Instantiate returned and
    // fmi2FreeInstance has not freed (the importer's contract).
    let comp = unsafe { &mut *c.cast::<Component>() };
    match catch_unwind(AssertUnwindSafe(|| f(comp))) {
        Ok(status) => status,
        Err(_) => {
            comp.log(
                FATAL,
                &format!("{function}: internal error (a panic, caught)"),
            );
            comp.instance.mode = Mode::Error;
            FATAL
        }
    }
}

/// `n` elements at `p` (empty when `n` is 0), or an error for a null pointer.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is a null pointer"));
    }
    // SAFETY: the importer passes arrays of `n` elements (FMI 2.0).
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is a null pointer"));
    }
    // SAFETY: as `slice`, writable.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

unsafe fn text(p: *const c_char) -> Option<String> {
    if p.is_null() {
        return None;
    }
    // SAFETY: a NUL-terminated string from the importer.
    Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

/// The directory a `file:` URI names (percent-decoded).
fn uri_path(uri: &str) -> Result<std::path::PathBuf, String> {
    let rest = uri
        .strip_prefix("file://localhost")
        .or_else(|| uri.strip_prefix("file://"))
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("fmuResourceLocation {uri:?} is not a file: URI"))?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).unwrap_or("");
            if let Ok(b) = u8::from_str_radix(hex, 16) {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    Ok(std::path::PathBuf::from(
        String::from_utf8_lossy(&out).into_owned(),
    ))
}

fn load(resources: &std::path::Path, guid: &str) -> Result<Instance, String> {
    let read = |name: &str| {
        let path = resources.join(name);
        std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))
    };
    let config: FmuConfig =
        toml::from_str(&read(CONFIG_FILE)?).map_err(|e| format!("resources/{CONFIG_FILE}: {e}"))?;
    if config.guid != guid {
        return Err(format!(
            "fmuGUID {guid} is not this FMU's ({}): the modelDescription.xml and the binary do not belong together",
            config.guid
        ));
    }
    Instance::new(config, read(SCENARIO_FILE)?)
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    fmu_guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: null or the importer's callbacks (FMI 2.0).
        let callbacks = unsafe { functions.as_ref() };
        let (logger, environment) = callbacks.map_or((None, std::ptr::null_mut()), |f| {
            (f.logger, f.component_environment)
        });
        // SAFETY: NUL-terminated strings from the importer, or null.
        let name = unsafe { text(instance_name) }.unwrap_or_default();
        let cname = c_text(&name);
        let fail = |message: String| {
            log_to(
                logger,
                environment,
                &cname,
                ERROR,
                &format!("fmi2Instantiate: {message}"),
            );
            std::ptr::null_mut::<c_void>()
        };
        if fmu_type != 1 {
            return fail(format!(
                "fmuType {fmu_type}: this FMU is for co-simulation only (fmi2CoSimulation = 1)"
            ));
        }
        // SAFETY: as above.
        let (Some(guid), Some(uri)) = (unsafe { text(fmu_guid) }, unsafe {
            text(resource_location)
        }) else {
            return fail("fmuGUID or fmuResourceLocation is a null pointer".into());
        };
        let instance = match uri_path(&uri).and_then(|dir| load(&dir, &guid)) {
            Ok(i) => i,
            Err(e) => return fail(e),
        };
        let comp = Box::new(Component {
            instance,
            name: cname.clone(),
            logger,
            environment,
            logging_on: logging_on != 0,
            strings: Vec::new(),
        });
        comp.log(OK, "instantiated");
        Box::into_raw(comp).cast::<c_void>()
    }));
    result.unwrap_or(std::ptr::null_mut())
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: a component fmi2Instantiate made, freed once (the
        // importer's contract).
        drop(unsafe { Box::from_raw(c.cast::<Component>()) });
    }));
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    // SAFETY: see `with`.
    unsafe {
        with(c, "fmi2SetDebugLogging", |comp| {
            comp.logging_on = logging_on != 0;
            OK
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tolerance_defined: c_int,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: c_int,
    _stop_time: f64,
) -> Status {
    // SAFETY: see `with`.
    unsafe {
        with(c, "fmi2SetupExperiment", |comp| {
            let r = if comp.instance.mode != Mode::Instantiated {
                Err("only after fmi2Instantiate or fmi2Reset".to_owned())
            } else if start_time != 0.0 {
                Err(format!("startTime {start_time} s: the run starts at 0 s"))
            } else {
                Ok(())
            };
            comp.status("fmi2SetupExperiment", r)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: see `with`.
    unsafe {
        with(c, "fmi2EnterInitializationMode", |comp| {
            let r = if comp.instance.mode == Mode::Instantiated {
                comp.instance.mode = Mode::Initialization;
                Ok(())
            } else {
                Err("only after fmi2Instantiate or fmi2Reset".to_owned())
            };
            comp.status("fmi2EnterInitializationMode", r)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: see `with`.
    unsafe {
        with(c, "fmi2ExitInitializationMode", |comp| {
            let r = if comp.instance.mode == Mode::Initialization {
                comp.instance
                    .start()
                    .map(|()| comp.instance.mode = Mode::Stepping)
            } else {
                Err("only in initialization mode".to_owned())
            };
            comp.status("fmi2ExitInitializationMode", r)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
    // SAFETY: see `with`.
    unsafe {
        with(c, "fmi2Terminate", |comp| {
            let r = comp.instance.terminate();
            comp.instance.mode = Mode::Terminated;
            comp.status("fmi2Terminate", r)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
    // SAFETY: see `with`.
    unsafe {
        with(c, "fmi2Reset", |comp| {
            let r = comp.instance.reset();
            comp.status("fmi2Reset", r)
        })
    }
}

macro_rules! getter {
    ($fn:ident, $c_ty:ty, $get:ident, $conv:expr) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $fn(
            c: *mut c_void,
            vr: *const c_uint,
            nvr: usize,
            value: *mut $c_ty,
        ) -> Status {
            // SAFETY: see `with`, `slice`.
            unsafe {
                with(c, stringify!($fn), |comp| {
                    let r = (|| {
                        let vr = slice(vr, nvr, "vr")?;
                        let value = slice_mut(value, nvr, "value")?;
                        for (v, out) in vr.iter().zip(value.iter_mut()) {
                            *out = $conv(comp.instance.$get(*v)?);
                        }
                        Ok(())
                    })();
                    comp.status(stringify!($fn), r)
                })
            }
        }
    };
}

macro_rules! setter {
    ($fn:ident, $c_ty:ty, $set:ident, $conv:expr) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $fn(
            c: *mut c_void,
            vr: *const c_uint,
            nvr: usize,
            value: *const $c_ty,
        ) -> Status {
            // SAFETY: see `with`, `slice`.
            unsafe {
                with(c, stringify!($fn), |comp| {
                    let r = (|| {
                        let vr = slice(vr, nvr, "vr")?;
                        let value = slice(value, nvr, "value")?;
                        for (v, x) in vr.iter().zip(value.iter()) {
                            comp.instance.$set(*v, $conv(*x))?;
                        }
                        Ok(())
                    })();
                    comp.status(stringify!($fn), r)
                })
            }
        }
    };
}

getter!(fmi2GetReal, f64, get_real, |x: f64| x);
getter!(fmi2GetInteger, c_int, get_integer, |x: i32| x);
getter!(fmi2GetBoolean, c_int, get_boolean, |x: bool| c_int::from(x));
setter!(fmi2SetReal, f64, set_real, |x: f64| x);
setter!(fmi2SetInteger, c_int, set_integer, |x: c_int| x);
setter!(fmi2SetBoolean, c_int, set_boolean, |x: c_int| x != 0);

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *mut *const c_char,
) -> Status {
    // SAFETY: see `with`, `slice`.
    unsafe {
        with(c, "fmi2GetString", |comp| {
            let r = (|| {
                let vr = slice(vr, nvr, "vr")?;
                let value = slice_mut(value, nvr, "value")?;
                let mut strings = Vec::with_capacity(nvr);
                for v in vr {
                    strings.push(c_text(comp.instance.get_string(*v)?));
                }
                for (s, out) in strings.iter().zip(value.iter_mut()) {
                    *out = s.as_ptr();
                }
                comp.strings = strings;
                Ok(())
            })();
            comp.status("fmi2GetString", r)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: *mut c_void,
    vr: *const c_uint,
    nvr: usize,
    value: *const *const c_char,
) -> Status {
    // SAFETY: see `with`, `slice`, `text`.
    unsafe {
        with(c, "fmi2SetString", |comp| {
            let r = (|| {
                let vr = slice(vr, nvr, "vr")?;
                let value = slice(value, nvr, "value")?;
                for (v, p) in vr.iter().zip(value) {
                    comp.instance.set_string(*v, text(*p).unwrap_or_default())?;
                }
                Ok(())
            })();
            comp.status("fmi2SetString", r)
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior: c_int,
) -> Status {
    // SAFETY: see `with`.
    unsafe {
        with(c, "fmi2DoStep", |comp| {
            let r = if comp.instance.mode == Mode::Stepping {
                comp.instance
                    .do_step(current_communication_point, communication_step_size)
            } else {
                Err("only after fmi2ExitInitializationMode (and before fmi2Terminate)".to_owned())
            };
            comp.status("fmi2DoStep", r)
        })
    }
}

/// An optional function this FMU does not provide: logged, fmi2Error.
unsafe fn unsupported(c: *mut c_void, function: &str, why: &str) -> Status {
    // SAFETY: see `with`.
    unsafe {
        with(c, function, |comp| {
            comp.log(ERROR, &format!("{function}: not supported ({why})"));
            ERROR
        })
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: *mut c_void) -> Status {
    // SAFETY: see `unsupported`.
    unsafe { unsupported(c, "fmi2CancelStep", "fmi2DoStep never returns fmi2Pending") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(c: *mut c_void, _state: *mut *mut c_void) -> Status {
    // SAFETY: see `unsupported`.
    unsafe { unsupported(c, "fmi2GetFMUstate", "canGetAndSetFMUstate = false") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: *mut c_void, _state: *mut c_void) -> Status {
    // SAFETY: see `unsupported`.
    unsafe { unsupported(c, "fmi2SetFMUstate", "canGetAndSetFMUstate = false") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: *mut c_void, _state: *mut *mut c_void) -> Status {
    // SAFETY: see `unsupported`.
    unsafe { unsupported(c, "fmi2FreeFMUstate", "canGetAndSetFMUstate = false") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: *mut c_void,
    _state: *mut c_void,
    _size: *mut usize,
) -> Status {
    // SAFETY: see `unsupported`.
    unsafe {
        unsupported(
            c,
            "fmi2SerializedFMUstateSize",
            "canSerializeFMUstate = false",
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: *mut c_void,
    _state: *mut c_void,
    _bytes: *mut c_char,
    _size: usize,
) -> Status {
    // SAFETY: see `unsupported`.
    unsafe { unsupported(c, "fmi2SerializeFMUstate", "canSerializeFMUstate = false") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: *mut c_void,
    _bytes: *const c_char,
    _size: usize,
    _state: *mut *mut c_void,
) -> Status {
    // SAFETY: see `unsupported`.
    unsafe { unsupported(c, "fmi2DeSerializeFMUstate", "canSerializeFMUstate = false") }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: *mut c_void,
    _unknown: *const c_uint,
    _n_unknown: usize,
    _known: *const c_uint,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Status {
    // SAFETY: see `unsupported`.
    unsafe {
        unsupported(
            c,
            "fmi2GetDirectionalDerivative",
            "providesDirectionalDerivative = false",
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: *mut c_void,
    _vr: *const c_uint,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Status {
    // SAFETY: see `unsupported`.
    unsafe {
        unsupported(
            c,
            "fmi2SetRealInputDerivatives",
            "canInterpolateInputs = false",
        )
    }
}

#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: *mut c_void,
    _vr: *const c_uint,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Status {
    // SAFETY: see `unsupported`.
    unsafe {
        unsupported(
            c,
            "fmi2GetRealOutputDerivatives",
            "maxOutputDerivativeOrder = 0",
        )
    }
}

macro_rules! status_query {
    ($fn:ident, $ty:ty) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $fn(c: *mut c_void, _kind: c_int, _value: *mut $ty) -> Status {
            // fmi2DoStep never returns fmi2Pending: there is no status to ask.
            // SAFETY: see `with`.
            unsafe {
                with(c, stringify!($fn), |comp| {
                    comp.log(
                        WARNING,
                        concat!(
                            stringify!($fn),
                            ": no asynchronous step to report on (fmi2Discard)"
                        ),
                    );
                    DISCARD
                })
            }
        }
    };
}

status_query!(fmi2GetStatus, Status);
status_query!(fmi2GetRealStatus, f64);
status_query!(fmi2GetIntegerStatus, c_int);
status_query!(fmi2GetBooleanStatus, c_int);
status_query!(fmi2GetStringStatus, *const c_char);
