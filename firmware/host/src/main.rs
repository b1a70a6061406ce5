//! Prints the checksum lines the firmware prints, computed on the host by the
//! same generic loop over the same table (`antislip-fw-loop`), and whether
//! the f64 default pipeline reproduced the simulator's own outputs.

use antislip_fw_loop::{
    Fp, NoClock, Pipeline, bank_line, bank_update, car_line, checksum_line, run, run_car,
    simulator_line,
};

fn report<T: Fp>() {
    for pipeline in Pipeline::ALL {
        let s = run::<T>(pipeline, &mut NoClock);
        println!("{}", checksum_line::<T>(pipeline, &s));
        if pipeline == Pipeline::BankDePaper && T::NAME == "f64" {
            println!("{}", simulator_line(&s));
        }
    }
    let (stat, checksum) = bank_update::<T>(&mut NoClock);
    println!("{}", bank_line::<T>(&stat, checksum));
    println!("{}", car_line::<T>(&run_car::<T>(&mut NoClock)));
}

fn main() {
    report::<f32>();
    report::<f64>();
}
