//! A network partition for one process: a Linux network namespace joined to the host by a veth pair, whose host end can
//! be taken down (partition) and up again (heal). Needs root (or CAP_NET_ADMIN) and `ip`; [`Netns::create`] says why
//! not where the machine does not allow it, so the test can skip with that reason.

use std::process::Command;

/// A namespace `ars-<pid>` with `10.213.<n>.2/30` inside and `10.213.<n>.1/30` on the host end.
pub struct Netns {
    pub name: String,
    host_if: String,
    pub host_ip: String,
    pub inner_ip: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("cannot run `ip`: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "`ip {}` failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl Netns {
    /// Creates the namespace and the link; `Err` is the reason a partition cannot be made here.
    pub fn create() -> Result<Netns, String> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("network namespaces need root (CAP_NET_ADMIN); not running as root".into());
        }
        let pid = std::process::id();
        let n = pid % 250 + 1;
        let ns = Netns {
            name: format!("ars-{pid}"),
            host_if: format!("arsh{pid}"),
            host_ip: format!("10.213.{n}.1"),
            inner_ip: format!("10.213.{n}.2"),
        };
        let inner_if = format!("arsn{pid}");
        ip(&["netns", "add", &ns.name])?;
        // From here `ns` cleans up on drop, also when a later step fails.
        ip(&[
            "link",
            "add",
            &ns.host_if,
            "type",
            "veth",
            "peer",
            "name",
            &inner_if,
        ])?;
        ip(&["link", "set", &inner_if, "netns", &ns.name])?;
        ip(&[
            "addr",
            "add",
            &format!("{}/30", ns.host_ip),
            "dev",
            &ns.host_if,
        ])?;
        ip(&["link", "set", &ns.host_if, "up"])?;
        let inside = |args: &[&str]| {
            let mut full = vec!["netns", "exec", ns.name.as_str(), "ip"];
            full.extend_from_slice(args);
            ip(&full)
        };
        inside(&[
            "addr",
            "add",
            &format!("{}/30", ns.inner_ip),
            "dev",
            &inner_if,
        ])?;
        inside(&["link", "set", &inner_if, "up"])?;
        inside(&["link", "set", "lo", "up"])?;
        Ok(ns)
    }

    /// The command prefix that runs a program inside the namespace.
    pub fn exec_prefix(&self) -> Vec<String> {
        ["ip", "netns", "exec", &self.name]
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// Cuts the link: packets stop both ways, TCP connections stall (no reset).
    pub fn partition(&self) -> Result<(), String> {
        ip(&["link", "set", &self.host_if, "down"])
    }

    pub fn heal(&self) -> Result<(), String> {
        ip(&["link", "set", &self.host_if, "up"])
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        // Deleting the namespace deletes its veth end, which deletes the pair.
        let _ = ip(&["link", "del", &self.host_if]);
        let _ = ip(&["netns", "del", &self.name]);
    }
}
