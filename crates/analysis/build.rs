//! Passes the git revision of the source, where it is a git checkout, to the Parquet
//! writer's metadata (`SEGFORCE_GIT_REVISION`); a build from a tarball has none.
use std::process::Command;

fn main() {
    println!("cargo:rerun-if-changed=../../.git/HEAD");
    println!("cargo:rerun-if-changed=../../.git/refs/heads");
    let revision = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|out| out.status.success())
        .map(|out| String::from_utf8_lossy(&out.stdout).trim().to_string())
        .filter(|r| !r.is_empty());
    if let Some(revision) = revision {
        println!("cargo:rustc-env=SEGFORCE_GIT_REVISION={revision}");
    }
}
