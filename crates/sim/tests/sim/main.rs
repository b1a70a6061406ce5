//! The integration tests of `antislip-sim` in one test binary, one module per
//! test file: the crate and its dependencies are linked once, not once per
//! file.

mod actuation;
mod car_plant;
mod car_truth;
mod closed_loop;
mod common;
mod plant;
mod resolved;
mod robust_front_end;
mod scenario_errors;
mod sensors;
mod speed_bound;
mod spelling;
mod stop_edges;
mod track;
mod vehicle_edges;
mod vehicle_run;
