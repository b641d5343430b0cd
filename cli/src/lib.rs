//! Library half of the `tptf` command: the subcommands' arguments and their adapters over
//! [`tptf_runner`] and [`tptf_report`], so that integration tests can call them directly.

pub mod commands;

/// A command that runs this very executable, for the child processes a long command spawns (a
/// grid's runs, for hours): `/proc/self/exe`, which stays this process's binary when the file
/// on disk is rebuilt meanwhile (the path would then name a deleted file, or a newer build),
/// with `argv[0]` the executable's path for messages and provenance. Elsewhere the path itself.
pub fn this_executable() -> anyhow::Result<std::process::Command> {
    use anyhow::Context;
    use std::os::unix::process::CommandExt;
    let exe = std::env::current_exe().context("locating the tptf executable")?;
    let shown = exe.to_string_lossy().trim_end_matches(" (deleted)").to_string();
    let own = std::path::Path::new("/proc/self/exe");
    let mut cmd = std::process::Command::new(if own.exists() { own } else { exe.as_path() });
    cmd.arg0(shown);
    Ok(cmd)
}

#[cfg(test)]
mod tests {
    #[test]
    fn this_executable_runs_this_very_binary_again() {
        // The test binary lists its own tests: the child is this binary, not another `tptf`.
        let name = "this_executable_runs_this_very_binary_again";
        let out = super::this_executable().unwrap().args(["--list", name]).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stdout).contains(&format!("{name}: test")));
    }
}
