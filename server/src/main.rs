//! The `grasplab` command: runs the lab server, benchmarks and figure generators.

fn main() -> anyhow::Result<()> {
    Ok(())
}
