//! The antislip control loop on a Cortex-M4F (qemu `mps2-an386`).
//!
//! Runs every pipeline of `antislip-fw-loop` (the anti-slip unit of
//! `antislip-wsp` in one configuration or another) in f32 and in f64 over
//! the input table recorded by the simulator, prints each checksum (the
//! host binary prints the same lines; `scripts/test-firmware.sh` compares
//! them), whether the f64 default pipeline reproduced the simulator's own
//! outputs, and the instruction counts of each unit update and each 16 ms
//! period, measured with SysTick under `-icount shift=0` (also as one JSON
//! row per pipeline, `count {…}`, which the script collects into
//! `firmware/counts.json`), then exits through semihosting.
//!
//! Instruction counts come from an emulator, not cycles on silicon: qemu
//! retires one instruction per virtual nanosecond, whatever the instruction.
#![no_std]
#![no_main]
// The car build (`--features car`) runs only the car row: the unit
// pipelines' reporting is compiled but unused there.
#![cfg_attr(feature = "car", allow(dead_code, unused_imports))]

use core::arch::asm;

use antislip_fw_loop::{
    BUDGET_INSTRUCTIONS, Clock, Fp, Pipeline, Stat, bank_line, bank_update, checksum_line, run,
    simulator_line,
};
#[cfg(feature = "car")]
use antislip_fw_loop::{car_line, run_car};
use cortex_m::peripheral::SYST;
use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};

/// SysTick's 24-bit down counter, extended in software: every read notices
/// a reload (the value went up) and adds 2^24. Reads must come at least
/// once per 2^24 ticks (0.67 s of virtual time at 25 MHz, 671 M
/// instructions), which every timed stage does.
struct SysTickClock {
    last: u32,
    high: u64,
}

impl SysTickClock {
    fn start(syst: &mut SYST, source: SystClkSource) -> Self {
        syst.disable_counter();
        syst.disable_interrupt();
        syst.set_clock_source(source);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
        Self {
            last: SYST::get_current(),
            high: 0,
        }
    }
}

impl Clock for SysTickClock {
    fn now(&mut self) -> u64 {
        let cvr = SYST::get_current();
        if cvr > self.last {
            self.high += 1 << 24;
        }
        self.last = cvr;
        self.high + u64::from(0x00FF_FFFF - cvr)
    }
}

/// `n` iterations of `subs; bne`: 2·n instructions.
#[inline(never)]
fn spin(n: u32) {
    // SAFETY: a register-only countdown loop.
    unsafe {
        asm!("1:", "subs {0}, {0}, #1", "bne 1b", inout(reg) n => _, options(nomem, nostack));
    }
}

/// Instructions per SysTick tick, as a ratio (instructions, ticks): the
/// difference of two known-length loops cancels the call overhead.
fn calibrate(clock: &mut SysTickClock) -> (u64, u64) {
    let (n1, n2) = (1_000_000u32, 3_000_000u32);
    let a = clock.now();
    spin(n1);
    let b = clock.now();
    spin(n2);
    let c = clock.now();
    let ticks = (c - b) - (b - a);
    (2 * u64::from(n2 - n1), ticks)
}

fn instr(ticks: u64, ratio: (u64, u64)) -> u64 {
    (ticks * ratio.0 + ratio.1 / 2) / ratio.1
}

/// One `icount` line of a stage: calls, mean, max and first, in
/// instructions.
fn icount(precision: &str, slug: &str, stage: &str, st: &Stat, ratio: (u64, u64)) {
    if st.calls > 0 {
        hprintln!(
            "icount {} {} {} calls {} mean {} max {} first {}",
            precision,
            slug,
            stage,
            st.calls,
            st.mean_scaled(|t| instr(t, ratio)),
            instr(st.max, ratio),
            instr(st.first, ratio)
        );
    }
}

fn report<T: Fp>(clock: &mut SysTickClock, ratio: (u64, u64)) {
    for pipeline in Pipeline::ALL {
        let s = run::<T>(pipeline, clock);
        hprintln!("{}", checksum_line::<T>(pipeline, &s));
        if pipeline == Pipeline::BankDePaper && T::NAME == "f64" {
            hprintln!("{}", simulator_line(&s));
        }
        let slug = pipeline.slug();
        icount(T::NAME, slug, "estimation-update", &s.estimation, ratio);
        icount(T::NAME, slug, "control-update", &s.control, ratio);
        icount(T::NAME, slug, "period", &s.period, ratio);
        let mean = |st: &Stat| st.mean_scaled(|t| instr(t, ratio));
        hprintln!(
            "count {{\"pipeline\": \"{}\", \"precision\": \"{}\", \"periods\": {}, \"mean_instructions\": {}, \"max_instructions\": {}, \"budget_instructions\": {}, \"estimation_update_mean_instructions\": {}, \"estimation_update_max_instructions\": {}, \"control_update_mean_instructions\": {}, \"control_update_max_instructions\": {}}}",
            pipeline.name(),
            T::NAME,
            s.periods,
            mean(&s.period),
            instr(s.period.max, ratio),
            BUDGET_INSTRUCTIONS,
            mean(&s.estimation),
            instr(s.estimation.max, ratio),
            mean(&s.control),
            instr(s.control.max, ratio)
        );
    }
    let (stat, checksum) = bank_update::<T>(clock);
    hprintln!("{}", bank_line::<T>(&stat, checksum));
    icount(T::NAME, "bank-update", "update", &stat, ratio);
    hprintln!(
        "count {{\"pipeline\": \"bank update\", \"precision\": \"{}\", \"periods\": {}, \"mean_instructions\": {}, \"max_instructions\": {}, \"budget_instructions\": {}}}",
        T::NAME,
        stat.calls,
        stat.mean_scaled(|t| instr(t, ratio)),
        instr(stat.max, ratio),
        BUDGET_INSTRUCTIONS
    );
}

/// The four-axle car unit's row (`--features car`): its checksum line, its
/// instruction counts per car update and per 16 ms period, its JSON row.
#[cfg(feature = "car")]
fn car_report<T: Fp>(clock: &mut SysTickClock, ratio: (u64, u64)) {
    let car = run_car::<T>(clock);
    hprintln!("{}", car_line::<T>(&car));
    icount(
        T::NAME,
        "car-4-paper-closed-form",
        "update",
        &car.update,
        ratio,
    );
    icount(
        T::NAME,
        "car-4-paper-closed-form",
        "period",
        &car.period,
        ratio,
    );
    hprintln!(
        "count {{\"pipeline\": \"car, 4 axles, paper RLS + closed form\", \"precision\": \"{}\", \"periods\": {}, \"mean_instructions\": {}, \"max_instructions\": {}, \"budget_instructions\": {}, \"car_update_mean_instructions\": {}, \"car_update_max_instructions\": {}}}",
        T::NAME,
        car.periods,
        car.period.mean_scaled(|t| instr(t, ratio)),
        instr(car.period.max, ratio),
        BUDGET_INSTRUCTIONS,
        car.update.mean_scaled(|t| instr(t, ratio)),
        instr(car.update.max, ratio)
    );
}

/// Instructions per call of e^x and of μ (means over `calls` calls).
fn kernels<T: Fp>(clock: &mut SysTickClock, ratio: (u64, u64), calls: u32) {
    let k = antislip_fw_loop::kernels::<T>(clock, calls);
    let per_call = |ticks: u64| (instr(ticks, ratio) + u64::from(calls) / 2) / u64::from(calls);
    hprintln!(
        "kernel {} calls {} exp {} mu {} libm-exp {}",
        T::NAME,
        calls,
        per_call(k.exp),
        per_call(k.mu),
        per_call(k.libm_exp)
    );
}

/// Stack painting: the free RAM between the end of the statics and the
/// current stack pointer (less a margin) is filled with a pattern at start;
/// at the end the lowest overwritten word gives the stack's high-water mark.
const PAINT: u32 = 0xA5A5_5A5A;
const MARGIN: usize = 1024;

unsafe extern "C" {
    static mut __sheap: u32;
    static _stack_start: u32;
}

fn paint_stack() {
    let bottom = &raw mut __sheap;
    let sp = cortex_m::register::msp::read() as usize - MARGIN;
    let mut p = bottom;
    while (p as usize) < sp {
        // SAFETY: free RAM between the statics and the stack, word aligned.
        unsafe {
            p.write_volatile(PAINT);
            p = p.add(1);
        }
    }
}

/// Bytes of stack used at most since [`paint_stack`].
fn stack_high_water() -> usize {
    let bottom = &raw mut __sheap;
    let top = (&raw const _stack_start) as usize;
    let mut p = bottom;
    // SAFETY: reads of the painted region and the live stack, word aligned.
    while (p as usize) < top && unsafe { p.read_volatile() } == PAINT {
        p = unsafe { p.add(1) };
    }
    top - p as usize
}

/// The state each part keeps between periods, in bytes.
fn sizes<T: Fp>() {
    use antislip_fw_loop::parts::*;
    use core::mem::size_of;
    hprintln!(
        "state {} unit {} (of which online-estimator {}: rls {} (the larger of recursive {}, bank {}), searcher {}; controller {}) bytes",
        T::NAME,
        size_of::<AntiSlipUnit<T>>(),
        size_of::<OnlineEstimator<T>>(),
        size_of::<Rls<T>>(),
        size_of::<RecursiveRls<T>>(),
        size_of::<BankRls<T>>(),
        size_of::<Searcher<T>>(),
        size_of::<Controller<T>>()
    );
}

#[entry]
fn main() -> ! {
    paint_stack();
    let mut cp = cortex_m::Peripherals::take().unwrap_or_else(|| fail("peripherals taken"));
    // The reference clock (CLKSOURCE = 0), for the record; then the
    // processor clock (CLKSOURCE = 1), which every count below uses.
    let mut reference = SysTickClock::start(&mut cp.SYST, SystClkSource::External);
    let r = calibrate(&mut reference);
    hprintln!(
        "calibration reference clock: {} instructions in {} ticks",
        r.0,
        r.1
    );
    let mut clock = SysTickClock::start(&mut cp.SYST, SystClkSource::Core);
    let ratio = calibrate(&mut clock);
    hprintln!(
        "calibration processor clock: {} instructions in {} ticks ({} instructions per tick)",
        ratio.0,
        ratio.1,
        instr(1, ratio)
    );
    #[cfg(not(feature = "car"))]
    {
        sizes::<f32>();
        sizes::<f64>();
        kernels::<f32>(&mut clock, ratio, 10_000);
        kernels::<f64>(&mut clock, ratio, 1_000);
        report::<f32>(&mut clock, ratio);
        report::<f64>(&mut clock, ratio);
    }
    #[cfg(feature = "car")]
    {
        car_report::<f32>(&mut clock, ratio);
        car_report::<f64>(&mut clock, ratio);
    }
    hprintln!(
        "ram statics {} bytes, stack high-water {} bytes",
        (&raw mut __sheap) as usize - 0x2000_0000,
        stack_high_water()
    );
    hprintln!("done");
    debug::exit(debug::EXIT_SUCCESS);
    fail("semihosting exit returned")
}

fn fail(why: &str) -> ! {
    hprintln!("FAIL: {}", why);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo<'_>) -> ! {
    hprintln!("PANIC: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}
