//! No allocation after create: a counting global allocator sees none in
//! thousands of updates, outputs and resets of every kind of handle, with
//! inputs that make the units fall back (NaN tachos) and slide.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::ptr;
use std::sync::atomic::{AtomicUsize, Ordering};

use antislip_capi::*;

/// Counts every allocation and reallocation of this process.
struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.dealloc(p, layout) }
    }
    unsafe fn realloc(&self, p: *mut u8, layout: Layout, size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::SeqCst);
        // SAFETY: the caller's contract, forwarded.
        unsafe { System.realloc(p, layout, size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn count() -> usize {
    ALLOCATIONS.load(Ordering::SeqCst)
}

/// One test only (the counter is global): create everything, then count.
#[test]
fn update_output_and_reset_never_allocate() {
    // SAFETY: valid pointers; handles freed once.
    unsafe {
        let before_create = count();
        let mut c64 = AntislipCarConfigF64::default();
        assert_eq!(
            antislip_car_f64_config_default(&mut c64),
            AntislipStatus::Ok
        );
        let mut car64 = ptr::null_mut();
        assert_eq!(antislip_car_f64_new(&c64, &mut car64), AntislipStatus::Ok);
        let mut c32 = AntislipCarConfigF32::default();
        assert_eq!(
            antislip_car_f32_config_default(&mut c32),
            AntislipStatus::Ok
        );
        let mut car32 = ptr::null_mut();
        assert_eq!(antislip_car_f32_new(&c32, &mut car32), AntislipStatus::Ok);
        let mut a64 = AntislipAxleConfigF64::default();
        assert_eq!(
            antislip_axle_f64_config_default(&mut a64),
            AntislipStatus::Ok
        );
        let mut axle64 = ptr::null_mut();
        assert_eq!(antislip_axle_f64_new(&a64, &mut axle64), AntislipStatus::Ok);
        let mut a32 = AntislipAxleConfigF32::default();
        assert_eq!(
            antislip_axle_f32_config_default(&mut a32),
            AntislipStatus::Ok
        );
        let mut axle32 = ptr::null_mut();
        assert_eq!(antislip_axle_f32_new(&a32, &mut axle32), AntislipStatus::Ok);
        // The counter counts: create allocated (one box per handle).
        assert!(count() >= before_create + 4, "the counter sees the boxes");

        let start = count();
        let mut out64: AntislipCarOutputF64 = std::mem::zeroed();
        let mut out32: AntislipCarOutputF32 = std::mem::zeroed();
        let mut ax64: AntislipAxleOutputF64 = std::mem::zeroed();
        let mut ax32: AntislipAxleOutputF32 = std::mem::zeroed();
        let mut in64: AntislipCarInputF64 = std::mem::zeroed();
        let mut in32: AntislipCarInputF32 = std::mem::zeroed();
        assert_eq!(
            antislip_car_f64_input_default(&mut in64),
            AntislipStatus::Ok
        );
        assert_eq!(
            antislip_car_f32_input_default(&mut in32),
            AntislipStatus::Ok
        );
        for k in 0..5000u32 {
            let t = f64::from(k) * 1e-3;
            let v = 22.0 - t;
            let slip = (t * 2.0).min(4.0);
            in64.time_s = t;
            in64.demand_kind = ANTISLIP_DEMAND_DECELERATION;
            in64.demand_value = 1.2;
            in64.has_acceleration = 1;
            in64.acceleration_m_s2 = -1.0;
            for i in 0..4 {
                in64.wheel_speeds_rad_s[i] = if k % 97 == 13 && i == 1 {
                    f64::NAN
                } else {
                    (v - slip * (1.0 + i as f64 * 0.2)) / 0.5
                };
            }
            in32.time_s = t as f32;
            in32.demand_kind = ANTISLIP_DEMAND_MAXIMUM;
            in32.wheel_speeds_rad_s = in64.wheel_speeds_rad_s.map(|w| w as f32);
            assert_eq!(
                antislip_car_f64_update(car64, &in64, &mut out64),
                AntislipStatus::Ok
            );
            assert_eq!(
                antislip_car_f32_update(car32, &in32, &mut out32),
                AntislipStatus::Ok
            );
            for i in 0..4 {
                assert_eq!(
                    antislip_car_f64_axle_output(car64, i, &mut ax64),
                    AntislipStatus::Ok
                );
                assert_eq!(
                    antislip_car_f32_axle_output(car32, i, &mut ax32),
                    AntislipStatus::Ok
                );
            }
            assert_eq!(
                antislip_car_f64_output(car64, &mut out64),
                AntislipStatus::Ok
            );
            let axle_in = AntislipAxleInputF64 {
                wheel_speed_rad_s: in64.wheel_speeds_rad_s[0],
                vehicle_speed_m_s: v,
                vehicle_speed_bound_m_s: v + 0.5,
                demand_torque_n_m: 15_000.0,
                applied_torque_n_m: 0.0,
                resistance_force_n: 200.0,
                has_vehicle_speed_bound: 1,
                has_applied_torque: 0,
            };
            let axle_in32 = AntislipAxleInputF32 {
                wheel_speed_rad_s: axle_in.wheel_speed_rad_s as f32,
                vehicle_speed_m_s: v as f32,
                vehicle_speed_bound_m_s: f32::NAN,
                demand_torque_n_m: f32::INFINITY,
                applied_torque_n_m: 0.0,
                resistance_force_n: 200.0,
                has_vehicle_speed_bound: 0,
                has_applied_torque: 0,
            };
            assert_eq!(
                antislip_axle_f64_update(axle64, &axle_in, &mut ax64),
                AntislipStatus::Ok
            );
            assert_eq!(
                antislip_axle_f32_update(axle32, &axle_in32, &mut ax32),
                AntislipStatus::Ok
            );
            assert_eq!(
                antislip_axle_f64_output(axle64, &mut ax64),
                AntislipStatus::Ok
            );
            if k == 2500 {
                assert_eq!(antislip_car_f64_reset(car64), AntislipStatus::Ok);
                assert_eq!(antislip_car_f32_reset(car32), AntislipStatus::Ok);
                assert_eq!(antislip_axle_f64_reset(axle64), AntislipStatus::Ok);
                assert_eq!(antislip_axle_f32_reset(axle32), AntislipStatus::Ok);
            }
        }
        let allocated = count() - start;
        // The runs did something: the units cut the demand and estimated.
        assert!(out64.torque_commands_n_m[3] < out64.demand_torques_n_m[3]);
        assert!(ax64.rejected_samples > 0 || ax64.peak_mu > 0.0);
        assert_eq!(allocated, 0, "{allocated} allocations in 5000 periods");

        antislip_car_f64_free(car64);
        antislip_car_f32_free(car32);
        antislip_axle_f64_free(axle64);
        antislip_axle_f32_free(axle32);
    }
}
