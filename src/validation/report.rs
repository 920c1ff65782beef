//! The validation table: printed, and written as JSON and markdown with the
//! date, commit and machine facts it was made with.

use super::{CaseOutcome, CheckResult};
use serde::Serialize;
use std::path::Path;

#[derive(Debug, Serialize)]
pub struct Report {
    pub date_utc: String,
    pub commit: String,
    pub drum_version: String,
    pub threads: usize,
    pub quick: bool,
    pub seconds: f64,
    pub passed: usize,
    pub failed: usize,
    /// Checks marked `known_failure` that fail as expected (they count as
    /// passed).
    pub known_failures: usize,
    pub cases: Vec<CaseOutcome>,
}

impl Report {
    pub fn new(
        cases: Vec<CaseOutcome>,
        quick: bool,
        seconds: f64,
        threads: usize,
        root: &Path,
    ) -> Report {
        let failed = cases.iter().filter(|c| !c.pass()).count();
        let known_failures = cases
            .iter()
            .flat_map(|c| &c.checks)
            .filter(|k| k.known_failure.is_some() && k.pass)
            .count();
        Report {
            date_utc: utc_now(),
            commit: git_commit(root),
            drum_version: env!("CARGO_PKG_VERSION").to_string(),
            threads,
            quick,
            seconds,
            passed: cases.len() - failed,
            failed,
            known_failures,
            cases,
        }
    }

    pub fn all_pass(&self) -> bool {
        self.failed == 0
    }

    /// " (N check(s) known to fail, counted as passed: `known FAIL`)" when
    /// there are any, else nothing.
    fn known_text(&self) -> String {
        match self.known_failures {
            0 => String::new(),
            n => format!(" ({n} check(s) known to fail, counted as passed: `known FAIL`)"),
        }
    }

    /// The table as aligned plain text, one line per check.
    pub fn text(&self) -> String {
        let mut rows = vec![[
            "case".to_string(),
            "tier".into(),
            "quantity".into(),
            "ours".into(),
            "reference".into(),
            "tolerance".into(),
            "result".into(),
        ]];
        for c in &self.cases {
            if let Some(e) = &c.error {
                rows.push([
                    c.case.clone(),
                    c.tier.clone(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    "-".into(),
                    format!("FAIL: {e}"),
                ]);
            }
            for k in &c.checks {
                rows.push([
                    k.case.clone(),
                    k.tier.clone(),
                    k.quantity.clone(),
                    format!("{:.6e}", k.ours),
                    format!("{:.6e}", k.reference),
                    format!("{} ({})", k.range_text(), k.tolerance_text),
                    k.verdict().into(),
                ]);
            }
        }
        let widths: Vec<usize> = (0..7)
            .map(|k| rows.iter().map(|r| r[k].chars().count()).max().unwrap_or(0))
            .collect();
        let mut out = String::new();
        for r in &rows {
            let cells: Vec<String> = r
                .iter()
                .zip(&widths)
                .enumerate()
                .map(|(k, (cell, &w))| {
                    if k == 6 {
                        cell.clone()
                    } else {
                        format!("{cell:<w$}")
                    }
                })
                .collect();
            out.push_str(cells.join("  ").trim_end());
            out.push('\n');
        }
        out.push_str(&format!(
            "{} of {} cases passed in {:.1} s{}\n",
            self.passed,
            self.passed + self.failed,
            self.seconds,
            self.known_text()
        ));
        out
    }

    pub fn markdown(&self) -> String {
        let mut md = format!(
            "# drum validation report\n\n- date (UTC): {}\n- commit: {}\n- drum {}, {} threads{}\n- {} of {} cases passed in {:.0} s{}\n\n\
             | case | tier | quantity | ours | reference | tolerance | result |\n|---|---|---|---|---|---|---|\n",
            self.date_utc,
            self.commit,
            self.drum_version,
            self.threads,
            if self.quick { ", quick cases only" } else { "" },
            self.passed,
            self.passed + self.failed,
            self.seconds,
            self.known_text()
        );
        for c in &self.cases {
            if let Some(e) = &c.error {
                md.push_str(&format!(
                    "| {} | {} | - | - | - | - | **FAIL**: {} |\n",
                    c.case, c.tier, e
                ));
            }
            for k in &c.checks {
                md.push_str(&format!(
                    "| {} | {} | {} | {:.6e} | {:.6e} | {} ({}) | {} |\n",
                    k.case,
                    k.tier,
                    k.quantity,
                    k.ours,
                    k.reference,
                    k.range_text(),
                    k.tolerance_text,
                    match k.verdict() {
                        v if k.pass => v.to_string(),
                        v => format!("**{v}**"),
                    }
                ));
            }
        }
        md.push_str("\n## Checks: what was compared and why the tolerance\n\n");
        for c in &self.cases {
            md.push_str(&format!("### {} ({:.1} s)\n\n", c.case, c.seconds));
            for k in &c.checks {
                md.push_str(&format!(
                    "- **{}**: {}. {}{}\n",
                    k.quantity,
                    k.detail.trim_start_matches("; "),
                    k.why,
                    match &k.known_failure {
                        Some(reason) => format!(" Known failure: {reason}"),
                        None => String::new(),
                    }
                ));
            }
            md.push('\n');
        }
        md
    }

    /// Writes `<stem>.json` and `<stem>.md` (a `.json` or `.md` suffix on
    /// `path` is dropped first).
    pub fn write(&self, path: &Path) -> Result<(), String> {
        let stem = match path.extension().and_then(|e| e.to_str()) {
            Some("json") | Some("md") => path.with_extension(""),
            _ => path.to_path_buf(),
        };
        let json = serde_json::to_string_pretty(self).map_err(|e| e.to_string())?;
        let write = |ext: &str, text: &str| {
            let p = stem.with_extension(ext);
            crate::io::write_atomic(&p, text.as_bytes())
                .map_err(|e| format!("cannot write {}: {e}", p.display()))
        };
        write("json", &json)?;
        write("md", &self.markdown())
    }
}

impl CheckResult {
    /// `pass` or `FAIL`; for a check marked `known_failure`, `known FAIL`
    /// while it fails (a pass of the check) and `FAIL (unexpected pass)`.
    pub fn verdict(&self) -> &'static str {
        match (self.within, self.known_failure.is_some()) {
            (true, false) => "pass",
            (false, false) => "FAIL",
            (false, true) if self.pass => "known FAIL",
            (false, true) => "FAIL (not measured)",
            (true, true) => "FAIL (unexpected pass)",
        }
    }

    /// The allowed range of ours - reference: `±t` when symmetric, else `[lower, upper]`.
    pub fn range_text(&self) -> String {
        if self.lower == -self.upper {
            format!("±{:.3e}", self.upper)
        } else {
            format!("[{:.3e}, {:.3e}]", self.lower, self.upper)
        }
    }
}

fn git_commit(root: &Path) -> String {
    let run = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .current_dir(root)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
    };
    match run(&["rev-parse", "HEAD"]) {
        Some(hash) => {
            let dirty = run(&["status", "--porcelain", "--untracked-files=no"])
                .is_some_and(|s| !s.is_empty());
            if dirty {
                format!("{hash} (with uncommitted changes)")
            } else {
                hash
            }
        }
        None => "unknown (not a git checkout)".into(),
    }
}

/// The current UTC time as `YYYY-MM-DD HH:MM:SS`.
fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}
