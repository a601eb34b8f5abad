//! `flexslew sweep`: many cases of one spec (docs/sweep.md), in parallel, into
//! `DIR/results.csv`; a re-run resumes; `--shard i/N` splits a sweep for a batch system's
//! array job, and `flexslew sweep merge --out DIR SHARD_DIR...` joins the shards.

use super::common::{catch_interrupts, check_interrupted, interrupted, print_json};
use flexslew::sweep::{merge, run_sweep, Event, Spec, SweepSettings};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct Args {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// The sweep spec (TOML, docs/sweep.md).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Output folder: results.csv, spec.toml, sweep_map.png.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only the cases with index ≡ i (mod N), 0 ≤ i < N (e.g. an array job's task id).
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Cases run at once (each on one thread) [default: the machine's cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print a summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Subcommand)]
pub enum Command {
    /// Merge the folders of a sweep's shards (same spec) into one.
    Merge {
        /// The shards' output folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged folder.
        #[arg(long)]
        out: PathBuf,
        /// Print a summary as one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{s}`: expected i/N with 0 ≤ i < N, e.g. 0/4");
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (i, n): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || i >= n {
        return Err(bad());
    }
    Ok((i, n))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if let Some(Command::Merge { dirs, out, json }) = args.command {
        let m = merge(&dirs, &out)?;
        if json {
            return print_json(&serde_json::json!({
                "total": m.total, "rows": m.rows, "duplicates": m.duplicates,
                "missing": m.missing, "results": m.results, "figure": m.figure,
            }));
        }
        eprintln!(
            "merged {} folders: {} of {} cases ({} missing, {} duplicates dropped) into {}",
            dirs.len(),
            m.rows,
            m.total,
            m.missing,
            m.duplicates,
            m.results.display()
        );
        return Ok(());
    }
    let (Some(spec_path), Some(out)) = (args.spec, args.out) else {
        anyhow::bail!("flexslew sweep needs --spec FILE and --out DIR (or: flexslew sweep merge --out DIR SHARD_DIR...)");
    };
    super::common::check_out_dir(Some(&out), "--out")?;
    let spec = Spec::read(&spec_path)?;
    let mut settings = SweepSettings::default();
    if let Some(s) = args.shard {
        settings.shard = s;
    }
    if let Some(j) = args.jobs {
        anyhow::ensure!(j >= 1, "--jobs 0: expected at least 1");
        settings.jobs = j;
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} cases, {elapsed} elapsed, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    catch_interrupts();
    let on_event = |e: Event| match e {
        Event::Started {
            total,
            in_shard,
            skipped,
            pending,
        } => {
            bar.set_length(pending as u64);
            if skipped > 0 || in_shard < total {
                bar.println(format!(
                    "{total} cases in the spec, {in_shard} in this shard, {skipped} already in results.csv, {pending} to run"
                ));
            }
        }
        Event::Finished { row, .. } => {
            if !row.ok() {
                bar.println(format!(
                    "case {}: {}: {}",
                    row.case.index, row.status, row.reason
                ));
            }
            bar.inc(1);
        }
    };
    let stop = || interrupted().is_some();
    let summary = run_sweep(&spec, &out, &settings, &on_event, &stop)?;
    bar.finish_and_clear();
    check_interrupted(&format!(
        "{} of the cases finished and are in {} (a re-run resumes)",
        summary.ran,
        summary.results.display()
    ))?;
    if args.json {
        return print_json(&serde_json::json!({
            "total": summary.total, "in_shard": summary.in_shard, "skipped": summary.skipped,
            "ran": summary.ran, "failed": summary.failed, "results": summary.results,
            "figure": summary.figure,
        }));
    }
    eprintln!(
        "{} cases run ({} failed or infeasible), {} skipped as done; results in {}",
        summary.ran,
        summary.failed,
        summary.skipped,
        summary.results.display()
    );
    Ok(())
}
