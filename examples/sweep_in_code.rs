//! A sweep built in code rather than in a sweep file: radio loss against policy on S1, three
//! seeds each, one row per run. `cargo run --release --example sweep_in_code`.

use ecoswarm::experiments::Stop;
use ecoswarm::prelude::*;
use ecoswarm::sweep::{Parameter, SampleMode, SweepSpec, SweepValue, plan, run_one};

fn parameter(path: &str, values: Vec<SweepValue>) -> Parameter {
    Parameter { path: path.into(), values, range: None, steps: 0 }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let base = ecoswarm::scenario::load_bundled("paper/dynamic_s1", &Assets::Bundled)?;
    let spec = SweepSpec {
        name: "loss-in-code".into(),
        base: "paper/dynamic_s1".into(),
        mode: SampleMode::Grid,
        parameters: vec![
            parameter("policy", ["adaptive", "leader-triggered"].map(|p| SweepValue::Text(p.into())).to_vec()),
            parameter("radio.loss_probability", [0.0, 0.2, 0.4].map(SweepValue::Float).to_vec()),
            parameter("seed", (1..=3).map(SweepValue::Int).collect()),
        ],
    };
    println!("{:>3}  {:<60} {:>10} {:>10}", "run", "parameters", "sensor mWh", "collisions");
    for run in plan(&spec) {
        let row = run_one(&base, &run, Stop::never(), None)?.expect("nothing stops it");
        let values: Vec<String> = run.values.iter().map(|(path, v)| format!("{path}={v}")).collect();
        println!("{:>3}  {:<60} {:>10.1} {:>10}", row.run, values.join(" "), row.sensor_mwh, row.collisions);
    }
    Ok(())
}
