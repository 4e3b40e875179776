//! `ecoswarm endurance`: mission life under each leadership rule and sensing policy
//! (`experiments::endurance`).

use std::path::PathBuf;

use ecoswarm::policy::Policy;
use ecoswarm::scenario::Leadership;

use super::output::{self, OutputFolder};
use super::{CliError, Context, say};

pub struct EnduranceArgs {
    /// The patrol; the bundled `endurance/patrol_v3` when `None`.
    pub scenario: Option<PathBuf>,
    /// Rules to fly (default: `DEFAULT_LEADERSHIPS`).
    pub leadership: Vec<Leadership>,
    /// `Some(true)`: the bundled `multirotor` profile's propulsion; `Some(false)`: none.
    pub propulsion: Option<bool>,
    /// Fly until every battery is empty (the loss of the swarm), not only the first.
    pub to_the_end: bool,
    pub jobs: usize,
    pub out: PathBuf,
    pub quiet: bool,
    pub force: bool,
}

/// A rule as the scenario writes it (`Fixed`, `RotateBelow(30)`, ...).
pub fn parse_leadership(text: &str) -> Result<Leadership, String> {
    ron::from_str::<Leadership>(text)
        .map_err(|e| format!("{text:?} is not a leadership rule (Fixed, RotateBelow(pct), RotateEvery(s), RotateBelowRelative(pct)): {e}"))
}

pub fn run(args: EnduranceArgs, ctx: &Context) -> Result<(), CliError> {
    let mut loaded = match &args.scenario {
        Some(path) => super::load_scenario(path, ctx)?,
        None => ecoswarm::scenario::load_bundled("endurance/patrol_v3", &ctx.assets)?,
    };
    match args.propulsion {
        Some(false) => loaded.hardware.propulsion = None,
        Some(true) if loaded.hardware.propulsion.is_none() => {
            let profile = ecoswarm::scenario::load_profile("multirotor", &ctx.assets)
                .ok_or_else(|| CliError::input("--propulsion on needs the multirotor hardware profile, and the assets have none"))??;
            loaded.hardware = profile;
        }
        _ => {}
    }
    let leaderships = if args.leadership.is_empty() { ecoswarm::experiments::DEFAULT_LEADERSHIPS.to_vec() } else { args.leadership.clone() };
    let folder = OutputFolder::claim(&args.out, &output::ENDURANCE, args.force)?;
    let policies = [Policy::AlwaysOn, Policy::LeaderTriggered, Policy::Adaptive];
    let runs = leaderships.len() * policies.len();
    if !args.quiet {
        say!(
            "endurance: {} · {runs} runs on {} threads · until {} empty",
            loaded.path.display(),
            args.jobs,
            if args.to_the_end { "every battery is" } else { "the first battery is" }
        );
    }
    let report = ecoswarm::experiments::endurance(&loaded, &leaderships, &policies, args.to_the_end, args.jobs, super::stop());
    let (Ok(csv_bytes), Ok(mut json_bytes)) = (csv_rows(&report.rows), serde_json::to_vec_pretty(&report)) else {
        return Err(CliError::failure("cannot serialise the endurance table"));
    };
    json_bytes.push(b'\n');
    ecoswarm::telemetry::write_files(&args.out, &[("endurance.csv", &csv_bytes), ("endurance.json", &json_bytes)])
        .map_err(|e| CliError::failure(format!("{}: {e}", args.out.display())))?;
    let mut written = vec!["endurance.csv".to_string(), "endurance.json".to_string()];
    let pictures = ecoswarm::plots::plot_endurance(&args.out, &report).map_err(|e| CliError::failure(e.to_string()))?;
    written.extend(pictures.iter().filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned())));
    folder.remove_stale(&written)?;
    if !args.quiet {
        say!(
            "{:<26} {:<17} {:>13} {:>13} {:>9} {:>11} {:>9} {:>8}",
            "leadership",
            "policy",
            "first_empty_s",
            "swarm_lost_s",
            "handovers",
            "total_mWh",
            "sensor_%",
            "contacts"
        );
        for r in &report.rows {
            let opt = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.1}"));
            say!(
                "{:<26} {:<17} {:>13} {:>13} {:>9} {:>11.1} {:>9.2} {:>8}",
                r.leadership,
                r.policy,
                opt(r.first_empty_s),
                opt(r.swarm_lost_s),
                format!("{}/{}", r.handovers, r.handovers_failed),
                r.total_mwh,
                r.sensor_share_pct,
                r.collisions
            );
        }
        for m in &report.models {
            say!(
                "{} {}: life {:.0} s against {:.0} s fixed, ratio {:.3}; model N·P_L/(P_L+(N−1)·P_F) = {:.3} (P_L {:.2} W, P_F {:.2} W): {:+.1}%",
                m.policy,
                m.leadership,
                m.rotating_life_s,
                m.fixed_life_s,
                m.measured_ratio,
                m.model_ratio,
                m.leader_w,
                m.follower_w,
                m.difference_pct
            );
        }
        for v in &report.savings {
            let pct = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:+.1}%"));
            say!(
                "{}: adaptive against always-on draws {:.1}% less mean power ({:.1}% less sensor power); mission life {} to the first empty battery, {} to the loss of the swarm",
                v.leadership,
                v.total_saved_pct,
                v.sensor_saved_pct,
                pct(v.life_gained_pct),
                pct(v.swarm_life_gained_pct)
            );
        }
        say!("{}", output::wrote(&args.out, &written));
    }
    if report.complete {
        Ok(())
    } else {
        Err(CliError::interrupted(format!(
            "interrupted: runs {:?} not done; {} holds the finished ones (\"complete\": false)",
            report.not_done,
            args.out.display()
        )))
    }
}

/// `endurance.csv`: one row per run, each agent's battery left joined by `;`.
fn csv_rows(rows: &[ecoswarm::experiments::EnduranceRow]) -> Result<Vec<u8>, csv::Error> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "scenario",
        "leadership",
        "policy",
        "propulsion",
        "first_empty_s",
        "swarm_lost_s",
        "handovers",
        "handovers_failed",
        "duration_s",
        "sensor_mwh",
        "compute_mwh",
        "radio_mwh",
        "propulsion_mwh",
        "total_mwh",
        "sensor_share_pct",
        "collisions",
        "battery_left_pct",
    ])?;
    for r in rows {
        let opt = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
        w.write_record([
            r.scenario.clone(),
            r.leadership.clone(),
            r.policy.to_string(),
            r.propulsion.to_string(),
            opt(r.first_empty_s),
            opt(r.swarm_lost_s),
            r.handovers.to_string(),
            r.handovers_failed.to_string(),
            r.duration_s.to_string(),
            r.sensor_mwh.to_string(),
            r.compute_mwh.to_string(),
            r.radio_mwh.to_string(),
            r.propulsion_mwh.to_string(),
            r.total_mwh.to_string(),
            r.sensor_share_pct.to_string(),
            r.collisions.to_string(),
            r.battery_left_pct.iter().map(|p| format!("{p:.3}")).collect::<Vec<_>>().join(";"),
        ])?;
    }
    w.into_inner().map_err(|e| e.into_error().into())
}
