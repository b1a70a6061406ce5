//! The exported functions. Every one runs inside [`guard`] (host:
//! `catch_unwind`), checks every pointer for NULL, and writes its outputs
//! only on success.
#![allow(unsafe_code)]

use core::ffi::{c_char, c_void};

use crate::error::{AntislipStatus, Error, guard, last_message};
use crate::handle::{AxleHandle, CarHandle};
use crate::types::{
    AntislipAxleConfig, AntislipAxleInput, AntislipAxleOutput, AntislipCarConfig, AntislipCarInput,
    AntislipCarOutput,
};

/// A car unit in `double` (opaque): create it with `antislip_car_f64_new`
/// (host) or `antislip_car_f64_init` (caller memory).
#[derive(Debug)]
pub struct AntislipCarF64(CarHandle<f64>);
/// A car unit in `float` (opaque): see [`AntislipCarF64`].
#[derive(Debug)]
pub struct AntislipCarF32(CarHandle<f32>);
/// One axle's anti-slip unit in `double` (opaque).
#[derive(Debug)]
pub struct AntislipAxleF64(AxleHandle<f64>);
/// One axle's anti-slip unit in `float` (opaque).
#[derive(Debug)]
pub struct AntislipAxleF32(AxleHandle<f32>);

/// The car configuration in `double`.
pub type AntislipCarConfigF64 = AntislipCarConfig<f64>;
/// The car configuration in `float`.
pub type AntislipCarConfigF32 = AntislipCarConfig<f32>;
/// The car input in `double`.
pub type AntislipCarInputF64 = AntislipCarInput<f64>;
/// The car input in `float`.
pub type AntislipCarInputF32 = AntislipCarInput<f32>;
/// The car output in `double`.
pub type AntislipCarOutputF64 = AntislipCarOutput<f64>;
/// The car output in `float`.
pub type AntislipCarOutputF32 = AntislipCarOutput<f32>;
/// The axle unit's configuration in `double`.
pub type AntislipAxleConfigF64 = AntislipAxleConfig<f64>;
/// The axle unit's configuration in `float`.
pub type AntislipAxleConfigF32 = AntislipAxleConfig<f32>;
/// The axle unit's input in `double`.
pub type AntislipAxleInputF64 = AntislipAxleInput<f64>;
/// The axle unit's input in `float`.
pub type AntislipAxleInputF32 = AntislipAxleInput<f32>;
/// The axle unit's output in `double`.
pub type AntislipAxleOutputF64 = AntislipAxleOutput<f64>;
/// The axle unit's output in `float`.
pub type AntislipAxleOutputF32 = AntislipAxleOutput<f32>;

// Handles hold no resource but their own block: `*_init` memory is simply
// given back by the caller, never dropped.
const _: () = assert!(!core::mem::needs_drop::<AntislipCarF64>());
const _: () = assert!(!core::mem::needs_drop::<AntislipCarF32>());
const _: () = assert!(!core::mem::needs_drop::<AntislipAxleF64>());
const _: () = assert!(!core::mem::needs_drop::<AntislipAxleF32>());

fn null() -> Error {
    Error::new(AntislipStatus::NullPointer)
}

/// `&*p`, or the NULL-pointer error.
///
/// # Safety
/// `p` is NULL or valid for reads of a `T` for `'a`.
unsafe fn get<'a, T>(p: *const T) -> Result<&'a T, Error> {
    // SAFETY: the caller's contract; NULL is checked by `as_ref`.
    unsafe { p.as_ref() }.ok_or_else(null)
}

/// `&mut *p`, or the NULL-pointer error.
///
/// # Safety
/// `p` is NULL or valid for reads and writes of a `T` for `'a`, with no
/// other reference to it.
unsafe fn get_mut<'a, T>(p: *mut T) -> Result<&'a mut T, Error> {
    // SAFETY: the caller's contract; NULL is checked by `as_mut`.
    unsafe { p.as_mut() }.ok_or_else(null)
}

/// Writes `value` to `p`, or the NULL-pointer error.
///
/// # Safety
/// `p` is NULL or valid for writes of a `T`.
unsafe fn put<T>(p: *mut T, value: T) -> Result<(), Error> {
    if p.is_null() {
        return Err(null());
    }
    // SAFETY: non-NULL, and valid for writes by the caller's contract; `T`
    // is a plain `Copy` struct or a pointer (no drop of the old bytes).
    unsafe { p.write(value) };
    Ok(())
}

/// Boxes the handle `make` builds and stores it in `*out`.
///
/// # Safety
/// `out` is NULL or valid for writes of a pointer.
#[cfg(feature = "std")]
unsafe fn boxed<H>(out: *mut *mut H, make: impl FnOnce() -> Result<H, Error>) -> AntislipStatus {
    guard(|| {
        if out.is_null() {
            return Err(null());
        }
        let handle = std::boxed::Box::new(make()?);
        // SAFETY: `out` is non-NULL and valid for writes (the contract).
        unsafe { put(out, std::boxed::Box::into_raw(handle)) }
    })
}

/// Frees a handle `boxed` made (NULL: nothing).
///
/// # Safety
/// `p` is NULL or a pointer `boxed` returned, not freed yet.
#[cfg(feature = "std")]
unsafe fn unbox<H>(p: *mut H) {
    if !p.is_null() {
        // SAFETY: `p` came from `Box::into_raw` and is freed once.
        drop(unsafe { std::boxed::Box::from_raw(p) });
    }
}

/// Builds the handle `make` builds in `memory` (`size` bytes) and stores
/// its address in `*out`.
///
/// # Safety
/// `memory` is NULL or valid for writes of `size` bytes, not used for
/// anything else while the handle lives; `out` is NULL or valid for writes
/// of a pointer.
unsafe fn placed<H>(
    memory: *mut c_void,
    size: usize,
    out: *mut *mut H,
    make: impl FnOnce() -> Result<H, Error>,
) -> AntislipStatus {
    guard(|| {
        if memory.is_null() || out.is_null() {
            return Err(null());
        }
        let (need, align) = (core::mem::size_of::<H>(), core::mem::align_of::<H>());
        if size < need || !(memory as usize).is_multiple_of(align) {
            return Err(Error::new(AntislipStatus::Memory).with(format_args!(
                "{size} bytes at {memory:p}: need at least {need} bytes aligned to {align}"
            )));
        }
        let handle = make()?;
        let p = memory.cast::<H>();
        // SAFETY: `p` is non-NULL, aligned and has room for an `H` (checked
        // above), and is the caller's to write (the contract).
        unsafe { p.write(handle) };
        // SAFETY: `out` is non-NULL and valid for writes (the contract).
        unsafe { put(out, p) }
    })
}

// ------------------------------------------------------------------ errors

/// The message of a status code (`ANTISLIP_STATUS_…`), NUL-terminated and
/// static; "unknown status" for a code that is none.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_status_message(status: i32) -> *const c_char {
    AntislipStatus::from_code(status)
        .map_or(c"unknown status", AntislipStatus::message)
        .as_ptr()
}

/// The last failed call's message, naming the parameter, the key and the
/// range where there is one. Host: this thread's last failure, valid until
/// the next failing call on this thread. `no_std`: the last failure's
/// status message (static).
#[unsafe(no_mangle)]
pub extern "C" fn antislip_last_error_message() -> *const c_char {
    last_message()
}

/// The library's version ("0.1.0"), NUL-terminated and static.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_version() -> *const c_char {
    c"0.1.0".as_ptr()
}

// ----------------------------------------------------------- car, double

/// Fills `*config` with the defaults (and its `struct_size`).
///
/// # Safety
/// `config` is NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_config_default(
    config: *mut AntislipCarConfigF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(config, AntislipCarConfig::default()) })
}

/// Fills `*input` with "nothing read": every tacho NaN, every flag 0, no
/// demand, t = 0.
///
/// # Safety
/// `input` is NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_input_default(
    input: *mut AntislipCarInputF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(input, AntislipCarInput::default()) })
}

/// Validates `*config` and creates a car unit on the heap (one block,
/// `antislip_car_f64_size()` bytes), stored in `*car`. Free it with
/// `antislip_car_f64_free`.
///
/// # Safety
/// `config` NULL or valid for reads; `car` NULL or valid for writes.
#[cfg(feature = "std")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_new(
    config: *const AntislipCarConfigF64,
    car: *mut *mut AntislipCarF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe { boxed(car, || Ok(AntislipCarF64(CarHandle::new(get(config)?)?))) }
}

/// Frees a car unit `antislip_car_f64_new` or `…_from_scenario` created
/// (NULL: nothing). Never for one `antislip_car_f64_init` placed.
///
/// # Safety
/// `car` is NULL or such a handle, not freed yet and not in use.
#[cfg(feature = "std")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_free(car: *mut AntislipCarF64) {
    let _ = guard(|| {
        // SAFETY: forwarded contract.
        unsafe { unbox(car) };
        Ok(())
    });
}

/// \[bytes\] The size of a car unit's handle: the memory `…_init` needs.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_car_f64_size() -> usize {
    core::mem::size_of::<AntislipCarF64>()
}

/// \[bytes\] The alignment `…_init`'s memory needs.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_car_f64_align() -> usize {
    core::mem::align_of::<AntislipCarF64>()
}

/// Validates `*config` and creates a car unit in `memory` (`size` bytes,
/// at least `antislip_car_f64_size()`, aligned to
/// `antislip_car_f64_align()`), its handle (= `memory`) stored in `*car`.
/// No allocation. The handle lives as long as the memory; do not pass it
/// to `…_free`.
///
/// # Safety
/// `memory` NULL or valid for writes of `size` bytes and left to the
/// handle while it is used; `config` NULL or valid for reads; `car` NULL
/// or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_init(
    memory: *mut c_void,
    size: usize,
    config: *const AntislipCarConfigF64,
    car: *mut *mut AntislipCarF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe {
        placed(memory, size, car, || {
            Ok(AntislipCarF64(CarHandle::new(get(config)?)?))
        })
    }
}

/// Runs one control period with `*input` and writes the result to
/// `*output` (NULL: not written; read it later with `…_output`). No
/// allocation.
///
/// # Safety
/// `car` NULL or a live handle not in use by another thread; `input` NULL
/// or valid for reads; `output` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_update(
    car: *mut AntislipCarF64,
    input: *const AntislipCarInputF64,
    output: *mut AntislipCarOutputF64,
) -> AntislipStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let (car, input) = unsafe { (get_mut(car)?, get(input)?) };
        let out = car.0.update(input)?;
        if output.is_null() {
            return Ok(());
        }
        // SAFETY: forwarded contract.
        unsafe { put(output, out) }
    })
}

/// Forgets all state, as after create (the configuration stays).
///
/// # Safety
/// `car` NULL or a live handle not in use by another thread.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_reset(car: *mut AntislipCarF64) -> AntislipStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { get_mut(car)? }.0.reset();
        Ok(())
    })
}

/// The last update's output (`ANTISLIP_STATUS_NOT_UPDATED` before one).
///
/// # Safety
/// `car` NULL or a live handle; `output` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_output(
    car: *const AntislipCarF64,
    output: *mut AntislipCarOutputF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(output, get(car)?.0.output()?) })
}

/// Axle `axle`'s anti-slip unit in the last update (0 = the leading axle;
/// its torque before the tacho-fault fallback).
///
/// # Safety
/// `car` NULL or a live handle; `output` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_axle_output(
    car: *const AntislipCarF64,
    axle: u32,
    output: *mut AntislipAxleOutputF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(output, get(car)?.0.axle_output(axle)?) })
}

/// The car's axle count (0 for NULL).
///
/// # Safety
/// `car` NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_axle_count(car: *const AntislipCarF64) -> u32 {
    // SAFETY: forwarded contract.
    unsafe { car.as_ref() }.map_or(0, |c| c.0.axle_count())
}

/// h \[s\]: the car's control period, one update (NaN for NULL).
///
/// # Safety
/// `car` NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_period_s(car: *const AntislipCarF64) -> f64 {
    // SAFETY: forwarded contract.
    unsafe { car.as_ref() }.map_or(f64::NAN, |c| c.0.period_s())
}

// ------------------------------------------------------------ car, float

/// Fills `*config` with the defaults (and its `struct_size`).
///
/// # Safety
/// `config` is NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_config_default(
    config: *mut AntislipCarConfigF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(config, AntislipCarConfig::default()) })
}

/// Fills `*input` with "nothing read" (see `antislip_car_f64_input_default`).
///
/// # Safety
/// `input` is NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_input_default(
    input: *mut AntislipCarInputF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(input, AntislipCarInput::default()) })
}

/// As `antislip_car_f64_new`, in `float`.
///
/// # Safety
/// `config` NULL or valid for reads; `car` NULL or valid for writes.
#[cfg(feature = "std")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_new(
    config: *const AntislipCarConfigF32,
    car: *mut *mut AntislipCarF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe { boxed(car, || Ok(AntislipCarF32(CarHandle::new(get(config)?)?))) }
}

/// As `antislip_car_f64_free`.
///
/// # Safety
/// `car` is NULL or a handle `antislip_car_f32_new` made, not freed yet.
#[cfg(feature = "std")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_free(car: *mut AntislipCarF32) {
    let _ = guard(|| {
        // SAFETY: forwarded contract.
        unsafe { unbox(car) };
        Ok(())
    });
}

/// \[bytes\] The size of a `float` car unit's handle.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_car_f32_size() -> usize {
    core::mem::size_of::<AntislipCarF32>()
}

/// \[bytes\] The alignment its memory needs.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_car_f32_align() -> usize {
    core::mem::align_of::<AntislipCarF32>()
}

/// As `antislip_car_f64_init`, in `float`.
///
/// # Safety
/// As `antislip_car_f64_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_init(
    memory: *mut c_void,
    size: usize,
    config: *const AntislipCarConfigF32,
    car: *mut *mut AntislipCarF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe {
        placed(memory, size, car, || {
            Ok(AntislipCarF32(CarHandle::new(get(config)?)?))
        })
    }
}

/// As `antislip_car_f64_update`, in `float`.
///
/// # Safety
/// As `antislip_car_f64_update`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_update(
    car: *mut AntislipCarF32,
    input: *const AntislipCarInputF32,
    output: *mut AntislipCarOutputF32,
) -> AntislipStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let (car, input) = unsafe { (get_mut(car)?, get(input)?) };
        let out = car.0.update(input)?;
        if output.is_null() {
            return Ok(());
        }
        // SAFETY: forwarded contract.
        unsafe { put(output, out) }
    })
}

/// As `antislip_car_f64_reset`.
///
/// # Safety
/// `car` NULL or a live handle not in use by another thread.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_reset(car: *mut AntislipCarF32) -> AntislipStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { get_mut(car)? }.0.reset();
        Ok(())
    })
}

/// As `antislip_car_f64_output`.
///
/// # Safety
/// `car` NULL or a live handle; `output` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_output(
    car: *const AntislipCarF32,
    output: *mut AntislipCarOutputF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(output, get(car)?.0.output()?) })
}

/// As `antislip_car_f64_axle_output`.
///
/// # Safety
/// `car` NULL or a live handle; `output` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_axle_output(
    car: *const AntislipCarF32,
    axle: u32,
    output: *mut AntislipAxleOutputF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(output, get(car)?.0.axle_output(axle)?) })
}

/// The car's axle count (0 for NULL).
///
/// # Safety
/// `car` NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_axle_count(car: *const AntislipCarF32) -> u32 {
    // SAFETY: forwarded contract.
    unsafe { car.as_ref() }.map_or(0, |c| c.0.axle_count())
}

/// h \[s\]: the car's control period (NaN for NULL).
///
/// # Safety
/// `car` NULL or a live handle.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f32_period_s(car: *const AntislipCarF32) -> f32 {
    // SAFETY: forwarded contract.
    unsafe { car.as_ref() }.map_or(f32::NAN, |c| c.0.period_s())
}

// ---------------------------------------------------------- axle, double

/// Fills `*config` with the defaults (and its `struct_size`).
///
/// # Safety
/// `config` is NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f64_config_default(
    config: *mut AntislipAxleConfigF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(config, AntislipAxleConfig::default()) })
}

/// Validates `*config` and creates an axle unit on the heap, stored in
/// `*axle`. Free it with `antislip_axle_f64_free`.
///
/// # Safety
/// `config` NULL or valid for reads; `axle` NULL or valid for writes.
#[cfg(feature = "std")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f64_new(
    config: *const AntislipAxleConfigF64,
    axle: *mut *mut AntislipAxleF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe { boxed(axle, || Ok(AntislipAxleF64(AxleHandle::new(get(config)?)?))) }
}

/// Frees an axle unit `…_new` or `…_from_scenario` created (NULL: nothing).
///
/// # Safety
/// `axle` is NULL or such a handle, not freed yet and not in use.
#[cfg(feature = "std")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f64_free(axle: *mut AntislipAxleF64) {
    let _ = guard(|| {
        // SAFETY: forwarded contract.
        unsafe { unbox(axle) };
        Ok(())
    });
}

/// \[bytes\] The size of an axle unit's handle.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_axle_f64_size() -> usize {
    core::mem::size_of::<AntislipAxleF64>()
}

/// \[bytes\] The alignment its memory needs.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_axle_f64_align() -> usize {
    core::mem::align_of::<AntislipAxleF64>()
}

/// Validates `*config` and creates an axle unit in `memory` (see
/// `antislip_car_f64_init`).
///
/// # Safety
/// As `antislip_car_f64_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f64_init(
    memory: *mut c_void,
    size: usize,
    config: *const AntislipAxleConfigF64,
    axle: *mut *mut AntislipAxleF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe {
        placed(memory, size, axle, || {
            Ok(AntislipAxleF64(AxleHandle::new(get(config)?)?))
        })
    }
}

/// Runs one control period (see `antislip_car_f64_update`).
///
/// # Safety
/// `axle` NULL or a live handle not in use by another thread; `input` NULL
/// or valid for reads; `output` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f64_update(
    axle: *mut AntislipAxleF64,
    input: *const AntislipAxleInputF64,
    output: *mut AntislipAxleOutputF64,
) -> AntislipStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let (axle, input) = unsafe { (get_mut(axle)?, get(input)?) };
        let out = axle.0.update(input)?;
        if output.is_null() {
            return Ok(());
        }
        // SAFETY: forwarded contract.
        unsafe { put(output, out) }
    })
}

/// Forgets all state, as after create.
///
/// # Safety
/// `axle` NULL or a live handle not in use by another thread.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f64_reset(axle: *mut AntislipAxleF64) -> AntislipStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { get_mut(axle)? }.0.reset();
        Ok(())
    })
}

/// The last update's output (`ANTISLIP_STATUS_NOT_UPDATED` before one).
///
/// # Safety
/// `axle` NULL or a live handle; `output` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f64_output(
    axle: *const AntislipAxleF64,
    output: *mut AntislipAxleOutputF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(output, get(axle)?.0.output()?) })
}

// ----------------------------------------------------------- axle, float

/// Fills `*config` with the defaults (and its `struct_size`).
///
/// # Safety
/// `config` is NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f32_config_default(
    config: *mut AntislipAxleConfigF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(config, AntislipAxleConfig::default()) })
}

/// As `antislip_axle_f64_new`, in `float`.
///
/// # Safety
/// `config` NULL or valid for reads; `axle` NULL or valid for writes.
#[cfg(feature = "std")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f32_new(
    config: *const AntislipAxleConfigF32,
    axle: *mut *mut AntislipAxleF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe { boxed(axle, || Ok(AntislipAxleF32(AxleHandle::new(get(config)?)?))) }
}

/// As `antislip_axle_f64_free`.
///
/// # Safety
/// `axle` is NULL or a handle `antislip_axle_f32_new` made, not freed yet.
#[cfg(feature = "std")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f32_free(axle: *mut AntislipAxleF32) {
    let _ = guard(|| {
        // SAFETY: forwarded contract.
        unsafe { unbox(axle) };
        Ok(())
    });
}

/// \[bytes\] The size of a `float` axle unit's handle.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_axle_f32_size() -> usize {
    core::mem::size_of::<AntislipAxleF32>()
}

/// \[bytes\] The alignment its memory needs.
#[unsafe(no_mangle)]
pub extern "C" fn antislip_axle_f32_align() -> usize {
    core::mem::align_of::<AntislipAxleF32>()
}

/// As `antislip_axle_f64_init`, in `float`.
///
/// # Safety
/// As `antislip_car_f64_init`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f32_init(
    memory: *mut c_void,
    size: usize,
    config: *const AntislipAxleConfigF32,
    axle: *mut *mut AntislipAxleF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe {
        placed(memory, size, axle, || {
            Ok(AntislipAxleF32(AxleHandle::new(get(config)?)?))
        })
    }
}

/// As `antislip_axle_f64_update`, in `float`.
///
/// # Safety
/// As `antislip_axle_f64_update`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f32_update(
    axle: *mut AntislipAxleF32,
    input: *const AntislipAxleInputF32,
    output: *mut AntislipAxleOutputF32,
) -> AntislipStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        let (axle, input) = unsafe { (get_mut(axle)?, get(input)?) };
        let out = axle.0.update(input)?;
        if output.is_null() {
            return Ok(());
        }
        // SAFETY: forwarded contract.
        unsafe { put(output, out) }
    })
}

/// As `antislip_axle_f64_reset`.
///
/// # Safety
/// `axle` NULL or a live handle not in use by another thread.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f32_reset(axle: *mut AntislipAxleF32) -> AntislipStatus {
    guard(|| {
        // SAFETY: forwarded contract.
        unsafe { get_mut(axle)? }.0.reset();
        Ok(())
    })
}

/// As `antislip_axle_f64_output`.
///
/// # Safety
/// `axle` NULL or a live handle; `output` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f32_output(
    axle: *const AntislipAxleF32,
    output: *mut AntislipAxleOutputF32,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    guard(|| unsafe { put(output, get(axle)?.0.output()?) })
}

// ------------------------------------------------- from a scenario (host)

/// The scenario in `text` (`len` bytes of UTF-8, no NUL needed).
///
/// # Safety
/// `text` NULL or valid for reads of `len` bytes.
#[cfg(feature = "toml")]
unsafe fn scenario(text: *const c_char, len: usize) -> Result<antislip_sim::Scenario, Error> {
    if text.is_null() {
        return Err(null());
    }
    // SAFETY: non-NULL and valid for `len` bytes (the contract).
    let bytes = unsafe { core::slice::from_raw_parts(text.cast::<u8>(), len) };
    let text = core::str::from_utf8(bytes).map_err(|e| {
        Error::new(AntislipStatus::Scenario).with(format_args!(
            "<scenario text>: not UTF-8 (invalid at byte {})",
            e.valid_up_to()
        ))
    })?;
    antislip_sim::Scenario::from_toml(text, "<scenario text>")
        .map_err(|e| Error::new(AntislipStatus::Scenario).with(format_args!("{e}")))
}

/// Creates the car unit a scenario TOML text configures (`len` bytes of
/// UTF-8; what `antislip run` runs it with: `Scenario::car()`), on the
/// heap, stored in `*car`. Free it with `antislip_car_f64_free`.
///
/// # Safety
/// `text` NULL or valid for reads of `len` bytes; `car` NULL or valid for
/// writes.
#[cfg(feature = "toml")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_car_f64_from_scenario(
    text: *const c_char,
    len: usize,
    car: *mut *mut AntislipCarF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe {
        boxed(car, || {
            let scenario = scenario(text, len)?;
            Ok(AntislipCarF64(CarHandle::from_rust(*scenario.car())?))
        })
    }
}

/// Creates axle `axle`'s anti-slip unit (0 = the leading axle) as a
/// scenario TOML text configures it, on the heap, stored in `*unit`. Free
/// it with `antislip_axle_f64_free`.
///
/// # Safety
/// `text` NULL or valid for reads of `len` bytes; `unit` NULL or valid for
/// writes.
#[cfg(feature = "toml")]
#[unsafe(no_mangle)]
pub unsafe extern "C" fn antislip_axle_f64_from_scenario(
    text: *const c_char,
    len: usize,
    axle: u32,
    unit: *mut *mut AntislipAxleF64,
) -> AntislipStatus {
    // SAFETY: forwarded contract.
    unsafe {
        boxed(unit, || {
            let scenario = scenario(text, len)?;
            let car = scenario.car();
            let i = usize::try_from(axle).unwrap_or(usize::MAX);
            if i >= car.axle_count {
                return Err(
                    Error::new(AntislipStatus::InvalidArgument).with(format_args!(
                        "axle = {axle}: the scenario's car has {} axles",
                        car.axle_count
                    )),
                );
            }
            Ok(AntislipAxleF64(AxleHandle::from_rust(car.units[i])?))
        })
    }
}
