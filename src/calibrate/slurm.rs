//! The Slurm job array of a campaign (`gtab sweep CAMPAIGN --out DIR --emit slurm`).
//!
//! One array task per case; task `i` runs case `i`'s command (by default `gtab simulate
//! DIR/cases/<case>/case.toml --out DIR/cases/<case>`) unless the case already has a result.json,
//! so resubmitting the same script after a partial run only redoes unfinished cases. After the
//! array, `gtab collect DIR` gathers the results into DIR/dataset.csv.

use super::campaign::Campaign;
use super::sweep::{CasePaths, case_command};
use std::fmt::Write as _;
use std::path::Path;

/// Scheduler settings written into the `#SBATCH` header.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// `--partition` (none = the cluster's default).
    pub partition: Option<String>,
    /// `--time` per task, `HH:MM:SS`.
    pub time_limit: String,
    /// `--cpus-per-task` (also given to the case as RAYON_NUM_THREADS).
    pub cpus_per_task: usize,
    /// `--array=...%N`: at most this many tasks at once (0 = no limit).
    pub max_concurrent: usize,
    /// Only these case indices become array tasks (sorted; None = all cases).
    pub cases: Option<Vec<usize>>,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        SlurmOptions {
            partition: None,
            time_limit: "02:00:00".into(),
            cpus_per_task: 1,
            max_concurrent: 0,
            cases: None,
        }
    }
}

fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// Renders the job-array script for `cases` (paths made absolute by the caller).
pub fn render_script(
    campaign: &Campaign,
    cases: &[CasePaths],
    out: &Path,
    exe: &Path,
    opts: &SlurmOptions,
) -> String {
    let mut s = String::new();
    let n = cases.len();
    let _ = writeln!(s, "#!/bin/bash");
    let _ = writeln!(
        s,
        "# Slurm job array for campaign `{}`: {n} cases, one per task.",
        campaign.name
    );
    let _ = writeln!(
        s,
        "# Written by `gtab sweep --emit slurm`; submit with `sbatch {}`,",
        quote(&out.join("sweep.sbatch").to_string_lossy())
    );
    let _ = writeln!(
        s,
        "# then gather the results with `gtab collect {}`.",
        quote(&out.to_string_lossy())
    );
    let _ = writeln!(
        s,
        "#SBATCH --job-name={}",
        quote(&format!("gtab-{}", campaign.name))
    );
    let limit = if opts.max_concurrent > 0 {
        format!("%{}", opts.max_concurrent)
    } else {
        String::new()
    };
    let tasks = match &opts.cases {
        Some(sel) => super::sweep::selection_to_array_list(sel),
        None => format!("0-{}", n.saturating_sub(1)),
    };
    let _ = writeln!(s, "#SBATCH --array={tasks}{limit}");
    let _ = writeln!(s, "#SBATCH --cpus-per-task={}", opts.cpus_per_task);
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --time={}", opts.time_limit);
    let _ = writeln!(
        s,
        "#SBATCH --output={}",
        quote(&out.join("cases").join("slurm-%A_%a.out").to_string_lossy())
    );
    if let Some(p) = &opts.partition {
        let _ = writeln!(s, "#SBATCH --partition={}", quote(p));
    }
    let _ = writeln!(s, "set -euo pipefail");
    let _ = writeln!(
        s,
        "export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-{}}}\"",
        opts.cpus_per_task
    );
    let _ = writeln!(s, "case \"$SLURM_ARRAY_TASK_ID\" in");
    for c in cases {
        let argv: Vec<String> = case_command(campaign, c, exe, false)
            .iter()
            .map(|a| quote(a))
            .collect();
        let dir = quote(&c.dir.to_string_lossy());
        let restart = if campaign.restart_flag {
            " $RESTART"
        } else {
            ""
        };
        let _ = writeln!(s, "  {})", c.spec.index);
        let _ = writeln!(s, "    DIR={dir}");
        let _ = writeln!(
            s,
            "    if [ -f \"$DIR/result.json\" ]; then echo \"{}: already finished\"; exit 0; fi",
            c.spec.name
        );
        if campaign.restart_flag {
            let _ = writeln!(
                s,
                "    RESTART=\"\"; if [ -e \"$DIR/checkpoint.bin\" ]; then RESTART=--restart; fi"
            );
        }
        let _ = writeln!(s, "    touch \"$DIR/.started\"");
        let _ = writeln!(
            s,
            "    exec {}{restart} >>\"$DIR/log.txt\" 2>&1",
            argv.join(" ")
        );
        let _ = writeln!(s, "    ;;");
    }
    let _ = writeln!(
        s,
        "  *) echo \"no case for array task $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;"
    );
    let _ = writeln!(s, "esac");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibrate::sweep::prepare;

    #[test]
    fn script_has_one_task_per_case_and_quotes_paths() {
        let text = "name = \"t\"\nrunner = \"model\"\n[product]\n\"a.x\" = [1, 2, 3]\n";
        let c = Campaign::from_toml_str(text, Path::new("c.toml")).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("my sweep");
        let cases = prepare(text, &c, &out).unwrap();
        let s = render_script(
            &c,
            &cases,
            &out,
            Path::new("/opt/gtab"),
            &SlurmOptions::default(),
        );
        assert!(s.contains("#SBATCH --array=0-2\n"), "{s}");
        assert!(s.contains("  2)\n"));
        assert!(!s.contains("  3)\n"));
        assert!(s.contains("exec /opt/gtab sweep --model-case '"), "{s}");
        assert!(s.contains("my sweep/cases/0001_x2/case.toml'"), "{s}");
    }
}
