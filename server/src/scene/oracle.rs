//! A scene's oracle: the best re-evaluated mean reward that `grasplab bench landscape` measured
//! in it, the line that learning is judged against.

use std::path::{Path, PathBuf};

/// The best re-evaluated grasp of a `bench landscape` run.
#[derive(Debug, Clone, PartialEq)]
pub struct Oracle {
    /// Its mean reward over the re-run seeds.
    pub mean: f64,
    /// Their sample standard deviation.
    pub std: f64,
    /// The `reevaluated.csv` it was read from.
    pub source: PathBuf,
}

/// An oracle file exists but cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("oracle {}: {reason}", path.display())]
pub struct OracleError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub reason: String,
}

/// The landscape directories an oracle for `scene` is looked up in, best first: the scene's
/// own, then, for `<object>-clutter`, the plain object's. The grasps are in the object frame, so
/// the plain scene's best grasp is also one in its clutter scene; the clutter changes the
/// reactive reach, which the scene's own landscape measures (`server/docs/landscapes/`).
pub fn oracle_candidates(scene: &str) -> Vec<&str> {
    let mut names = vec![scene];
    names.extend(scene.strip_suffix("-clutter"));
    names
}

/// Reads the oracle from the first of `<dir>/<name>/reevaluated.csv` over `names` that exists:
/// the highest `mean` in it, with its `std`. None when no file exists.
///
/// # Errors
/// If a file exists but has no `mean` or `std` column, an unparsable value or no row.
pub fn read_oracle(dir: &Path, names: &[&str]) -> Result<Option<Oracle>, OracleError> {
    for name in names {
        let path = dir.join(name).join("reevaluated.csv");
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        return best_of(&text)
            .map(|(mean, std)| {
                Some(Oracle {
                    mean,
                    std,
                    source: path.clone(),
                })
            })
            .map_err(|reason| OracleError { path, reason });
    }
    Ok(None)
}

/// The highest mean of a `reevaluated.csv` and its std.
fn best_of(text: &str) -> Result<(f64, f64), String> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| h.trim() == name)
            .ok_or_else(|| format!("no {name:?} column in the header"))
    };
    let (m, s) = (column("mean")?, column("std")?);
    let mut best: Option<(f64, f64)> = None;
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let cells: Vec<&str> = line.split(',').collect();
        let num = |c: usize| {
            cells
                .get(c)
                .and_then(|v| v.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("row {}: column {c} is not a number", i + 2))
        };
        let (mean, std) = (num(m)?, num(s)?);
        if best.is_none_or(|(b, _)| mean > b) {
            best = Some((mean, std));
        }
    }
    best.ok_or_else(|| "no re-evaluated grasp".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_oracle_is_the_best_mean_of_the_scene_or_else_the_plain_object() {
        let dir = tempfile::tempdir().unwrap();
        let names = oracle_candidates("wooden-box-clutter");
        assert_eq!(names, ["wooden-box-clutter", "wooden-box"]);
        assert_eq!(read_oracle(dir.path(), &names).unwrap(), None);
        std::fs::create_dir(dir.path().join("wooden-box")).unwrap();
        let csv = "rank,index,x,y,z,rx,ry,rz,first_reward,mean,std,lifts,seed_1\n\
                   1,4,0,0,0,0,0,0,0.7,0.6500,0.0500,10,0.6\n\
                   2,9,0,0,0,0,0,0,0.9,0.7000,0.2000,10,0.7\n";
        std::fs::write(dir.path().join("wooden-box/reevaluated.csv"), csv).unwrap();
        let or = read_oracle(dir.path(), &names).unwrap().unwrap();
        assert_eq!(
            (or.mean, or.std),
            (0.7, 0.2),
            "the highest mean, whatever its rank"
        );
        std::fs::create_dir(dir.path().join("wooden-box-clutter")).unwrap();
        std::fs::write(
            dir.path().join("wooden-box-clutter/reevaluated.csv"),
            "rank,mean\n1,0.5\n",
        )
        .unwrap();
        let err = read_oracle(dir.path(), &names).unwrap_err().to_string();
        assert!(err.contains("\"std\""), "{err}");
    }
}
