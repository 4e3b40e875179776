//! `ecoswarm sweep SWEEP.ron` (resumable, shardable, stopped cleanly by Ctrl-C) and
//! `ecoswarm merge OUT SHARD…` (only a whole sweep, unless `--allow-partial`).

use std::path::{Path, PathBuf};

use super::{CliError, Context, say};

pub struct SweepArgs {
    pub sweep: PathBuf,
    pub out: PathBuf,
    pub shard: Option<(usize, usize)>,
    pub jobs: Option<usize>,
    pub keep_runs: bool,
    pub quiet: bool,
}

/// `I/N` with I < N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s.split_once('/').ok_or("expected I/N, e.g. 0/4")?;
    let (i, n): (usize, usize) = (i.parse().map_err(|_| "I is not a number")?, n.parse().map_err(|_| "N is not a number")?);
    if n == 0 || i >= n { Err(format!("shard {i}/{n}: need 0 ≤ I < N")) } else { Ok((i, n)) }
}

pub fn run(args: SweepArgs, ctx: &Context) -> Result<(), CliError> {
    let sweep = ecoswarm::sweep::load_sweep_with_base(&args.sweep, &ctx.assets)?;
    let mut runs = ecoswarm::sweep::plan(&sweep.spec);
    let total = runs.len();
    if let Some((i, n)) = args.shard {
        runs = ecoswarm::sweep::shard(runs, i, n);
    }
    let manifest = ecoswarm::sweep::SweepManifest::new(&sweep, total, args.shard);
    let jobs = args.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let bar = super::progress::bar(runs.len() as u64, "sweep", args.quiet);
    let result = ecoswarm::sweep::run_sweep(&sweep.base, &manifest, &runs, &args.out, jobs, args.keep_runs, super::stop(), |done, todo| {
        bar.set_length(todo as u64);
        bar.set_position(done as u64);
    });
    bar.finish_and_clear();
    let progress = result.map_err(CliError::input)?;
    if !args.quiet {
        say!(
            "{}: {} runs in this shard of {total}; {} flown, {} already done; {}/results.csv",
            sweep.spec.name,
            runs.len(),
            progress.flown,
            progress.already_done,
            args.out.display()
        );
    }
    if progress.not_done > 0 {
        return Err(CliError::interrupted(format!(
            "interrupted: {} of {} runs not done; run the same command again to resume",
            progress.not_done,
            runs.len()
        )));
    }
    Ok(())
}

pub fn merge(out: &Path, shards: &[PathBuf], allow_partial: bool, quiet: bool) -> Result<(), CliError> {
    let inputs: Vec<&Path> = shards.iter().map(PathBuf::as_path).collect();
    let report = ecoswarm::sweep::merge(out, &inputs, allow_partial).map_err(CliError::input)?;
    if !quiet {
        say!(
            "merged {} of {} runs from {} folders into {}/results.csv{}",
            report.merged_runs,
            report.total_runs,
            shards.len(),
            out.display(),
            if report.partial { format!(" (PARTIAL: {} runs missing, listed in merge.json)", report.missing_runs.len()) } else { String::new() }
        );
    }
    Ok(())
}
