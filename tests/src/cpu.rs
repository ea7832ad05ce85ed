//! CPU time of processes, for the benchmark's "CPU per agent": another process's from `/proc/<pid>/stat`, our own from
//! `getrusage`.

use crate::HarnessError;

/// User + system CPU seconds `pid` has used so far (Linux).
pub fn process_cpu_s(pid: u32) -> Result<f64, HarnessError> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat"))?;
    // The command name (field 2) may contain spaces; fields after its closing parenthesis are plain.
    let after = text
        .rfind(')')
        .map(|i| &text[i + 1..])
        .ok_or_else(|| parse(pid, "no ')' in stat"))?;
    let fields: Vec<&str> = after.split_whitespace().collect();
    // After the name: state(3) ppid(4) … utime is field 14, stime 15 → indices 11, 12 here.
    let ticks = |i: usize| -> Result<f64, HarnessError> {
        fields
            .get(i)
            .and_then(|f| f.parse::<f64>().ok())
            .ok_or_else(|| parse(pid, "short stat line"))
    };
    // SAFETY: sysconf has no preconditions.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    let hz = if hz > 0 { hz as f64 } else { 100.0 };
    Ok((ticks(11)? + ticks(12)?) / hz)
}

/// User + system CPU seconds this process has used so far.
pub fn own_cpu_s() -> f64 {
    // SAFETY: getrusage writes into the zeroed struct we pass.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return 0.0;
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    s(u.ru_utime) + s(u.ru_stime)
}

fn parse(pid: u32, message: &str) -> HarnessError {
    HarnessError::Parse {
        what: format!("/proc/{pid}/stat"),
        message: message.to_string(),
    }
}
