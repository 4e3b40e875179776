//! `ecoswarm stress`: random fields × fault mixes × policies (`experiments::stress`).

use std::path::PathBuf;

use super::output::{self, OutputFolder};
use super::{CliError, Context, say};

pub struct StressArgs {
    pub runs: u32,
    pub seed: u64,
    /// The mission the fields are put in; the bundled `paper/static` when `None`.
    pub scenario: Option<PathBuf>,
    pub out: PathBuf,
    pub quiet: bool,
    pub force: bool,
}

pub fn run(args: StressArgs, ctx: &Context) -> Result<(), CliError> {
    let loaded = match &args.scenario {
        Some(path) => super::load_scenario(path, ctx)?,
        None => ecoswarm::scenario::load_bundled("paper/static", &ctx.assets)?,
    };
    let folder = OutputFolder::claim(&args.out, &output::STRESS, args.force)?;
    let bar = super::progress::bar(u64::from(args.runs), "stress", args.quiet);
    let report = ecoswarm::experiments::stress(&loaded, args.runs, args.seed, super::stop(), |k| bar.set_position(u64::from(k)));
    bar.finish_and_clear();
    let (Ok(csv_bytes), Ok(mut json_bytes)) = (ecoswarm::telemetry::csv_bytes(&report.rows), serde_json::to_vec_pretty(&report)) else {
        return Err(CliError::failure("cannot serialise the stress table"));
    };
    json_bytes.push(b'\n');
    // Each field as a scenario file, to fly it again with `ecoswarm run`.
    let mut fields = Vec::new();
    for (run, field) in report.fields.iter().enumerate() {
        let text = ron::ser::to_string_pretty(field, ron::ser::PrettyConfig::default())
            .map_err(|e| CliError::failure(format!("cannot write field {run}: {e}")))?;
        fields.push((format!("field-{run}.ron"), text));
    }
    let fail = |e: std::io::Error| CliError::failure(format!("{}: {e}", args.out.display()));
    let named: Vec<(&str, &[u8])> = fields.iter().map(|(n, t)| (n.as_str(), t.as_bytes())).collect();
    ecoswarm::telemetry::write_files(&args.out.join("fields"), &named).map_err(fail)?;
    ecoswarm::telemetry::write_files(&args.out, &[("stress.csv", &csv_bytes), ("stress.json", &json_bytes)]).map_err(fail)?;
    let mut written = vec!["stress.csv".to_string(), "stress.json".to_string()];
    written.extend(fields.iter().map(|(n, _)| format!("fields/{n}")));
    folder.remove_stale(&written)?;
    if !args.quiet {
        say!("{} random fields from seed {}, each under every policy", report.fields_done, args.seed);
        say!(
            "{:<17} {:>5} {:>10} {:>14} {:>11} {:>16} {:>15}",
            "policy",
            "runs",
            "collisions",
            "runs_collided",
            "near_misses",
            "danger_off_s",
            "sensor_mWh"
        );
        for t in &report.totals {
            say!(
                "{:<17} {:>5} {:>10} {:>14} {:>11} {:>16.1} {:>15.1}",
                t.policy,
                t.runs,
                t.collisions,
                t.runs_with_collisions,
                t.near_misses,
                t.danger_sensor_off_s,
                t.mean_sensor_mwh
            );
        }
        if report.adaptive_worse_on.is_empty() {
            say!("adaptive collided on no field where always-on did not");
        } else {
            say!("adaptive collided where always-on did not on fields {:?}", report.adaptive_worse_on);
        }
        say!("wrote {}/{{stress.csv, stress.json}} and {} fields/field-K.ron", args.out.display(), fields.len());
    }
    if report.complete {
        Ok(())
    } else {
        Err(CliError::interrupted(format!(
            "interrupted: {} of {} fields flown under every policy; {} holds them (\"complete\": false)",
            report.fields_done,
            report.fields_planned,
            args.out.display()
        )))
    }
}
