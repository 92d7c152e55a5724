//! Shard `I` of `N` of a study's design: the contiguous block of base rows `[I Nb / N, (I + 1)
//! Nb / N)` of a study of `Nb` base rows, with every design of those rows (A, B, AB_i, BA_i):
//! the shards share no design and their sizes differ by at most one base row. Under Slurm,
//! `--shard slurm` takes `I` and `N` from the array job's environment ([`Shard::from_slurm`]).
//! Running a shard is [`crate::shard`]'s job.

use std::fmt;
use std::ops::Range;

/// Shard `index` of `count` (0-based).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

/// What `--shard` was given, before the environment and the study are consulted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardSpec {
    /// `I/N`.
    Given(Shard),
    /// `slurm`: from `SLURM_ARRAY_TASK_ID`, `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_COUNT`.
    Slurm,
}

/// A `--shard` value that cannot work; the message says what is allowed (exit code 2).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--shard {given}: {reason}")]
pub struct ShardError {
    pub given: String,
    pub reason: String,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl ShardSpec {
    /// Parses `I/N` or `slurm`.
    pub fn parse(text: &str) -> Result<ShardSpec, ShardError> {
        let fail = |reason: String| ShardError {
            given: text.to_string(),
            reason,
        };
        if text == "slurm" {
            return Ok(ShardSpec::Slurm);
        }
        let (i, n) = text.split_once('/').ok_or_else(|| {
            fail("expected I/N, shard I of N counted from 0 (e.g. 0/4), or slurm".into())
        })?;
        let number = |s: &str, what: &str| {
            s.trim().parse::<usize>().map_err(|_| {
                fail(format!(
                    "the {what} {s:?} is not a whole number; expected I/N (e.g. 0/4)"
                ))
            })
        };
        let shard = Shard {
            index: number(i, "shard index")?,
            count: number(n, "number of shards")?,
        };
        shard.check_count().map_err(fail)?;
        Ok(ShardSpec::Given(shard))
    }

    /// The shard, reading a Slurm array's variables through `env` for `slurm`.
    pub fn resolve(self, env: impl Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        match self {
            ShardSpec::Given(s) => Ok(s),
            ShardSpec::Slurm => Shard::from_slurm(env),
        }
    }
}

impl Shard {
    fn check_count(&self) -> Result<(), String> {
        if self.count < 1 {
            return Err(format!(
                "the number of shards is {}; it must be at least 1",
                self.count
            ));
        }
        if self.index >= self.count {
            return Err(format!(
                "shard index {} is out of range: with {} shards it is 0 to {}",
                self.index,
                self.count,
                self.count - 1
            ));
        }
        Ok(())
    }

    /// The shard of this task of a Slurm array job: `I = SLURM_ARRAY_TASK_ID -
    /// SLURM_ARRAY_TASK_MIN`, `N = SLURM_ARRAY_TASK_COUNT`. The array must be contiguous
    /// (`--array=0-7`, or `3-10`): `SLURM_ARRAY_TASK_MAX - MIN + 1 = COUNT` and step 1, since
    /// a gap (`--array=0,2,5` or `0-6:2`) would leave the skipped shards' designs to no task.
    pub fn from_slurm(env: impl Fn(&str) -> Option<String>) -> Result<Shard, ShardError> {
        let fail = |reason: String| ShardError {
            given: "slurm".into(),
            reason,
        };
        let var = |name: &str| -> Result<Option<usize>, ShardError> {
            match env(name) {
                None => Ok(None),
                Some(v) => v
                    .trim()
                    .parse::<usize>()
                    .map(Some)
                    .map_err(|_| fail(format!("{name} = {v:?} is not a whole number"))),
            }
        };
        let required = |name: &str| -> Result<usize, ShardError> {
            var(name)?.ok_or_else(|| {
                fail(format!(
                    "{name} is not set: --shard slurm runs inside a Slurm array job (sbatch --array=0-N-1); elsewhere give --shard I/N"
                ))
            })
        };
        let id = required("SLURM_ARRAY_TASK_ID")?;
        let min = required("SLURM_ARRAY_TASK_MIN")?;
        let count = required("SLURM_ARRAY_TASK_COUNT")?;
        let max = var("SLURM_ARRAY_TASK_MAX")?;
        let step = var("SLURM_ARRAY_TASK_STEP")?;
        let gap = match (max, step) {
            (Some(max), _) if max + 1 != min + count => Some(format!(
                "the array is not contiguous: tasks {min} to {max} but {count} of them"
            )),
            (_, Some(step)) if step != 1 => {
                Some(format!("the array is not contiguous: its step is {step}"))
            }
            _ => None,
        };
        if let Some(why) = gap {
            return Err(fail(format!(
                "{why}; submit one contiguous array, one task per shard (--array=0-{}), and rerun failed tasks with --shard I/N (in the shipped recipe: FLEXSA_SHARDS=N; README, Running on a cluster)",
                count.max(1) - 1
            )));
        }
        if id < min {
            return Err(fail(format!(
                "SLURM_ARRAY_TASK_ID = {id} is below SLURM_ARRAY_TASK_MIN = {min}"
            )));
        }
        let shard = Shard {
            index: id - min,
            count,
        };
        shard.check_count().map_err(fail)?;
        Ok(shard)
    }

    /// Checks the shard against a study of `base_samples` base rows: each shard needs one.
    pub fn check_for(&self, base_samples: usize) -> Result<(), ShardError> {
        if self.count > base_samples {
            return Err(ShardError {
                given: self.to_string(),
                reason: format!(
                    "{} shards but the study has {base_samples} base rows (sampling.base_samples); use at most {base_samples} shards",
                    self.count
                ),
            });
        }
        Ok(())
    }

    /// The shard's base rows in a study of `base_samples` base rows.
    pub fn base_rows(&self, base_samples: usize) -> Range<usize> {
        let edge = |i: usize| i * base_samples / self.count;
        edge(self.index)..edge(self.index + 1)
    }

    /// The default store name of the shard for a study file stem: `<stem>.shard-I-of-N`.
    pub fn store_stem(&self, stem: &str) -> String {
        format!("{stem}.shard-{}-of-{}", self.index, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |name| {
            vars.iter()
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        }
    }

    /// Truth: the definition `[I Nb / N, (I + 1) Nb / N)`: the shards tile `0..Nb` in order,
    /// and their sizes differ by at most one.
    #[test]
    fn shards_tile_the_base_rows_in_order() {
        for (nb, n) in [(64, 4), (64, 7), (10, 10), (1000, 3), (5, 1)] {
            let mut next = 0;
            let mut sizes = Vec::new();
            for i in 0..n {
                let r = Shard { index: i, count: n }.base_rows(nb);
                assert_eq!(r.start, next, "Nb {nb}, N {n}, shard {i}");
                next = r.end;
                sizes.push(r.len());
            }
            assert_eq!(next, nb);
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1 && *lo >= 1, "sizes {sizes:?}");
        }
    }

    #[test]
    fn parses_i_of_n_and_refuses_what_cannot_be_a_shard() {
        assert_eq!(
            ShardSpec::parse("3/4").unwrap(),
            ShardSpec::Given(Shard { index: 3, count: 4 })
        );
        assert_eq!(ShardSpec::parse("slurm").unwrap(), ShardSpec::Slurm);
        for (bad, says) in [
            ("4/4", "out of range: with 4 shards it is 0 to 3"),
            ("0/0", "must be at least 1"),
            ("-1/4", "not a whole number"),
            ("1of4", "expected I/N"),
            ("a/4", "not a whole number"),
        ] {
            let e = ShardSpec::parse(bad).unwrap_err().to_string();
            assert!(e.starts_with(&format!("--shard {bad}: ")), "{e}");
            assert!(e.contains(says), "{bad}: {e}");
        }
        let e = Shard {
            index: 0,
            count: 65,
        }
        .check_for(64)
        .unwrap_err();
        assert!(e.to_string().contains("use at most 64 shards"), "{e}");
    }

    /// Truth: Slurm's definitions of the array variables (sbatch(1), OUTPUT ENVIRONMENT
    /// VARIABLES): `--array=3-6` gives tasks 3..6 with MIN 3, MAX 6, COUNT 4, STEP 1.
    #[test]
    fn a_slurm_array_task_is_its_shard_and_gaps_are_refused() {
        let array = |id: &str| {
            vec![
                ("SLURM_ARRAY_TASK_ID", id.to_string()),
                ("SLURM_ARRAY_TASK_MIN", "3".into()),
                ("SLURM_ARRAY_TASK_MAX", "6".into()),
                ("SLURM_ARRAY_TASK_COUNT", "4".into()),
                ("SLURM_ARRAY_TASK_STEP", "1".into()),
            ]
        };
        for (id, index) in [("3", 0), ("5", 2), ("6", 3)] {
            let vars = array(id);
            let v: Vec<(&str, &str)> = vars.iter().map(|(k, v)| (*k, v.as_str())).collect();
            assert_eq!(
                Shard::from_slurm(env(&v)).unwrap(),
                Shard { index, count: 4 }
            );
        }
        let e = Shard::from_slurm(env(&[])).unwrap_err().to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_ID is not set"), "{e}");
        let e = Shard::from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
        ]))
        .unwrap_err()
        .to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_COUNT is not set"), "{e}");
        // --array=0,2,5: three tasks over 0..5.
        let e = Shard::from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("not contiguous: tasks 0 to 5 but 3 of them"),
            "{e}"
        );
        // --array=0-6:2 (four tasks, step 2), told by its step alone.
        let e = Shard::from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]))
        .unwrap_err()
        .to_string();
        assert!(e.contains("its step is 2"), "{e}");
        let e = Shard::from_slurm(env(&[
            ("SLURM_ARRAY_TASK_ID", "x"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("SLURM_ARRAY_TASK_ID = \"x\" is not a whole number"),
            "{e}"
        );
    }
}
