//! Shards: which designs one process of an array job takes, read from `K/N` or from the
//! scheduler's environment (Slurm job arrays, Kubernetes Indexed Jobs), and the file names a
//! shard writes, so that every shard of a sweep can share one output folder.

use std::ops::Range;

use crate::error::Result;

/// One shard of a sweep: it takes the designs whose id mod `count` is `index`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shard {
    /// 0-based index, `< count`.
    pub index: usize,
    /// Number of shards, ≥ 1.
    pub count: usize,
}

impl Shard {
    /// The whole sweep as one shard.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// `K/N` with 1 ≤ K ≤ N, or `auto` (see [`Shard::from_env`]); `count` is `--shard-count`.
    pub fn parse(s: &str, count: Option<usize>) -> Result<Shard> {
        if s == "auto" {
            return Shard::from_env(&|k| std::env::var(k).ok(), count);
        }
        if count.is_some() {
            return Err(crate::error::usage(
                "--shard-count",
                format!("only with --shard auto (--shard {s} names its count)"),
            ));
        }
        let bad = || {
            crate::error::usage(
                &format!("--shard {s}"),
                "write K/N with 1 ≤ K ≤ N (e.g. 2/8), or auto",
            )
        };
        let (k, n) = s.split_once('/').ok_or_else(bad)?;
        let (k, n): (usize, usize) = (
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if n == 0 || k == 0 || k > n {
            return Err(bad());
        }
        Ok(Shard {
            index: k - 1,
            count: n,
        })
    }

    /// The shard of this process of an array job:
    /// - Slurm: `SLURM_ARRAY_TASK_ID` less `SLURM_ARRAY_TASK_MIN` (0 when unset) of
    ///   `SLURM_ARRAY_TASK_COUNT` tasks; the array must step by 1;
    /// - Kubernetes Indexed Job: `JOB_COMPLETION_INDEX` of `count` (`--shard-count`, the Job's
    ///   `completions`).
    ///
    /// `count`, where given with Slurm, must agree with the array's.
    pub fn from_env(var: &dyn Fn(&str) -> Option<String>, count: Option<usize>) -> Result<Shard> {
        let num = |key: &str| -> Result<Option<usize>> {
            match var(key) {
                None => Ok(None),
                Some(v) => v.trim().parse::<usize>().map(Some).map_err(|_| {
                    crate::error::usage(
                        "--shard auto",
                        format!("{key}={v:?} is not a non-negative integer"),
                    )
                }),
            }
        };
        let shard = if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let n = num("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                crate::error::usage(
                    "--shard auto",
                    "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not",
                )
            })?;
            if let Some(step) = num("SLURM_ARRAY_TASK_STEP")? {
                if step != 1 {
                    return Err(crate::error::usage(
                        "--shard auto",
                        format!(
                            "the Slurm array steps by {step} \
                         (SLURM_ARRAY_TASK_STEP); use an array with step 1, e.g. --array=0-{}",
                            n.saturating_sub(1)
                        ),
                    ));
                }
            }
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            if id < min || id - min >= n {
                return Err(crate::error::usage(
                    "--shard auto",
                    format!(
                        "SLURM_ARRAY_TASK_ID={id} is outside the array's {n} tasks \
                     from SLURM_ARRAY_TASK_MIN={min}"
                    ),
                ));
            }
            if let Some(c) = count {
                if c != n {
                    return Err(crate::error::usage(
                        "--shard-count",
                        format!("{c} disagrees with SLURM_ARRAY_TASK_COUNT={n}"),
                    ));
                }
            }
            Shard {
                index: id - min,
                count: n,
            }
        } else if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let n = count.ok_or_else(|| {
                crate::error::usage(
                    "--shard auto",
                    "JOB_COMPLETION_INDEX is set; give the Job's completions \
                     as --shard-count N",
                )
            })?;
            if n == 0 || index >= n {
                return Err(crate::error::usage(
                    "--shard auto",
                    format!("JOB_COMPLETION_INDEX={index} is not below --shard-count {n}"),
                ));
            }
            Shard { index, count: n }
        } else {
            return Err(crate::error::usage(
                "--shard auto",
                "neither SLURM_ARRAY_TASK_ID (a Slurm job array) nor \
                 JOB_COMPLETION_INDEX (a Kubernetes Indexed Job) is set; give --shard K/N",
            ));
        };
        Ok(shard)
    }

    /// "2/8" (1-based), as users write it.
    pub fn label(&self) -> String {
        format!("{}/{}", self.index + 1, self.count)
    }

    /// "shard-0002-of-0008": what this shard's files are named after.
    pub fn tag(&self) -> String {
        format!("shard-{:04}-of-{:04}", self.index + 1, self.count)
    }

    /// The shard's manifest file name.
    pub fn manifest_name(&self) -> String {
        format!("manifest-{}.json", self.tag())
    }

    /// The advisory lock file a running shard holds.
    pub fn lock_name(&self) -> String {
        format!(".lock-{}", self.tag())
    }

    /// The part file name of chunk `chunk` of this shard.
    pub fn part_name(&self, chunk: usize) -> String {
        format!("part-{}-chunk-{chunk:06}.parquet", self.tag())
    }

    /// Number of designs of a sweep of `total` designs in this shard.
    pub fn designs(&self, total: usize) -> usize {
        if total > self.index {
            (total - self.index).div_ceil(self.count)
        } else {
            0
        }
    }

    /// The design id of the shard's `position`-th design.
    pub fn design_id(&self, position: usize) -> usize {
        self.index + position * self.count
    }

    /// The shard positions of chunk `chunk` (chunks of `chunk_designs`, the last one shorter)
    /// among the shard's first `designs` designs.
    pub fn chunk_positions(chunk: usize, chunk_designs: usize, designs: usize) -> Range<usize> {
        let start = (chunk * chunk_designs).min(designs);
        start..(start + chunk_designs).min(designs)
    }
}

/// A shard-qualified file name's shard, if it has one: `manifest-shard-0002-of-0008.json` →
/// shard 2/8.
pub fn shard_of_name(name: &str) -> Option<Shard> {
    let i = name.find("shard-")?;
    let rest = &name[i + "shard-".len()..];
    let (k, rest) = rest.split_once("-of-")?;
    let n: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
    let (k, n): (usize, usize) = (k.parse().ok()?, n.parse().ok()?);
    (k >= 1 && k <= n).then_some(Shard {
        index: k - 1,
        count: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        let m: HashMap<&str, &str> = pairs.iter().copied().collect();
        move |k| m.get(k).map(|v| v.to_string())
    }

    #[test]
    fn k_of_n_is_one_based() {
        assert_eq!(
            Shard::parse("2/8", None).unwrap(),
            Shard { index: 1, count: 8 }
        );
        for bad in ["0/8", "9/8", "x", "1/0", "/3"] {
            assert!(Shard::parse(bad, None).is_err(), "{bad}");
        }
        assert!(Shard::parse("1/2", Some(2)).is_err());
    }

    #[test]
    fn slurm_and_kubernetes_environments() {
        let s = Shard::from_env(
            &env(&[
                ("SLURM_ARRAY_TASK_ID", "3"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ]),
            None,
        )
        .unwrap();
        assert_eq!(s, Shard { index: 3, count: 4 });
        // An array 1-4 (SLURM_ARRAY_TASK_MIN = 1): task 1 is the first shard.
        let s = Shard::from_env(
            &env(&[
                ("SLURM_ARRAY_TASK_ID", "1"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
            ]),
            None,
        )
        .unwrap();
        assert_eq!(s, Shard { index: 0, count: 4 });
        let e = Shard::from_env(
            &env(&[
                ("SLURM_ARRAY_TASK_ID", "4"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
            ]),
            None,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("SLURM_ARRAY_TASK_STEP"), "{e}");
        let s = Shard::from_env(&env(&[("JOB_COMPLETION_INDEX", "0")]), Some(5)).unwrap();
        assert_eq!(s, Shard { index: 0, count: 5 });
        let e = Shard::from_env(&env(&[("JOB_COMPLETION_INDEX", "0")]), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--shard-count"), "{e}");
        let e = Shard::from_env(&env(&[("JOB_COMPLETION_INDEX", "5")]), Some(5))
            .unwrap_err()
            .to_string();
        assert!(e.contains("JOB_COMPLETION_INDEX=5"), "{e}");
        let e = Shard::from_env(&env(&[]), None).unwrap_err().to_string();
        assert!(e.contains("--shard K/N"), "{e}");
    }

    #[test]
    fn shards_partition_the_designs_and_name_their_files() {
        // 10 designs over 3 shards: 4 + 3 + 3, each id exactly once.
        let mut seen = vec![0; 10];
        for k in 0..3 {
            let s = Shard { index: k, count: 3 };
            for p in 0..s.designs(10) {
                seen[s.design_id(p)] += 1;
            }
        }
        assert_eq!(seen, vec![1; 10]);
        assert_eq!(Shard { index: 5, count: 3 }.designs(4), 0);
        assert_eq!(Shard::chunk_positions(1, 4, 6), 4..6);
        assert_eq!(Shard::chunk_positions(2, 4, 6), 6..6);
        let s = Shard { index: 1, count: 8 };
        assert_eq!(
            s.part_name(3),
            "part-shard-0002-of-0008-chunk-000003.parquet"
        );
        assert_eq!(shard_of_name(&s.manifest_name()), Some(s));
        assert_eq!(shard_of_name(&s.part_name(7)), Some(s));
        assert_eq!(shard_of_name("manifest.json"), None);
    }
}
