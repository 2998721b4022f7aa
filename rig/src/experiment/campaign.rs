//! Campaign files: several experiment runs and their comparison.
//!
//! ```toml
//! [campaign]
//! name = "demo"
//! # either a list of experiment files (relative to this file) ...
//! experiments = ["heave-only-catenary.toml", "heave-only-taut.toml"]
//! # ... or a product over a base experiment:
//! # base = "heave-only-catenary.toml"
//! # profiles = ["../waves/heave-only.csv", "../waves/hpr-1.csv"]   # relative to this file
//! # controllers = ["catenary", "taut"]
//! # feedbacks = ["mocap"]
//! repeats = 1          # seeds seed, seed+1, ... (default 1)
//! duration_s = 60.0    # optional: overrides every run's duration
//! seed = 7             # optional: overrides every run's seed
//! ```
//!
//! Each run is named after its experiment (`<name>`, or for a product
//! `<base name>-<profile stem>-<controller>-<feedback>`), with `-r<repeat>` appended when
//! `repeats > 1`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::spec::{
    ControllerKind, ExperimentFile, FeedbackKind, MAX_SEED, check_name, relative_to, repeat_seed,
};
use crate::config::{ConfigError, InvalidValue, Validate, load_validated, positive};

/// A campaign file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignFile {
    /// The `[campaign]` table.
    pub campaign: CampaignSection,
}

/// The `[campaign]` table.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSection {
    /// The campaign's name (used in the folder name).
    pub name: String,
    /// Experiment files, relative to the campaign file.
    #[serde(default)]
    pub experiments: Vec<PathBuf>,
    /// The base experiment of a product.
    #[serde(default)]
    pub base: Option<PathBuf>,
    /// Profiles of a product (relative to the campaign file); default: the base's profile.
    #[serde(default)]
    pub profiles: Vec<PathBuf>,
    /// Controllers of a product; default: the base's.
    #[serde(default)]
    pub controllers: Vec<ControllerKind>,
    /// Feedbacks of a product; default: the base's.
    #[serde(default)]
    pub feedbacks: Vec<FeedbackKind>,
    /// Repeats of every run, with seeds seed, seed+1, …
    #[serde(default = "one")]
    pub repeats: u32,
    /// Overrides every run's duration (s).
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Overrides every run's seed.
    #[serde(default)]
    pub seed: Option<u64>,
}

fn one() -> u32 {
    1
}

impl Validate for CampaignFile {
    fn validate(&self) -> Result<(), InvalidValue> {
        let c = &self.campaign;
        check_name("campaign.name", &c.name)?;
        match (c.experiments.is_empty(), &c.base) {
            (true, None) => {
                return Err(InvalidValue::new(
                    "campaign.experiments",
                    "give either `experiments = [...]` or a `base` experiment for a product",
                ));
            }
            (false, Some(_)) => {
                return Err(InvalidValue::new(
                    "campaign.base",
                    "give either `experiments` or `base`, not both",
                ));
            }
            (false, None) => {
                if !c.profiles.is_empty() || !c.controllers.is_empty() || !c.feedbacks.is_empty() {
                    return Err(InvalidValue::new(
                        "campaign.profiles",
                        "profiles/controllers/feedbacks need a `base` experiment",
                    ));
                }
            }
            (true, Some(_)) => {}
        }
        if c.repeats == 0 || c.repeats > 1000 {
            return Err(InvalidValue::new(
                "campaign.repeats",
                format!("must be 1–1000, got {}", c.repeats),
            ));
        }
        if let Some(d) = c.duration_s {
            positive("campaign.duration_s", d)?;
        }
        Ok(())
    }
}

/// One run of a campaign (or the single run of an experiment file).
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    /// The run's folder name inside the campaign (or the experiment's name).
    pub run_name: String,
    /// The experiment file it came from (paths in `experiment` are relative to it).
    pub source: PathBuf,
    /// The experiment, with the campaign's overrides applied.
    pub experiment: ExperimentFile,
    /// The repeat index (0-based).
    pub repeat: u32,
}

/// Whether a TOML file is a campaign (it has a `[campaign]` table).
pub fn is_campaign(path: &Path) -> Result<bool, ConfigError> {
    let table: toml::Table = crate::config::load_toml(path)?;
    Ok(table.contains_key("campaign"))
}

/// Reads a campaign file and expands it into its runs (experiment files read and validated).
pub fn expand(path: &Path) -> Result<(CampaignFile, Vec<PlannedRun>), ConfigError> {
    let file: CampaignFile = load_validated(path)?;
    let c = &file.campaign;
    let mut bases: Vec<(PathBuf, ExperimentFile, String)> = Vec::new();
    if let Some(base) = &c.base {
        let (base_path, exp) = load_experiment(path, "campaign.base", base)?;
        let profiles: Vec<Option<PathBuf>> = if c.profiles.is_empty() {
            vec![None]
        } else {
            c.profiles
                .iter()
                .map(|p| Some(relative_to(path, p)))
                .collect()
        };
        let controllers = non_empty_or(&c.controllers, exp.controller);
        let feedbacks = non_empty_or(&c.feedbacks, exp.feedback);
        for profile in &profiles {
            for &controller in &controllers {
                for &feedback in &feedbacks {
                    let mut e = exp.clone();
                    let stem = match profile {
                        Some(p) => {
                            e.profile = absolute(p);
                            stem_of(p)
                        }
                        None => stem_of(&exp.profile),
                    };
                    e.controller = controller;
                    e.feedback = feedback;
                    let name = format!(
                        "{}-{}-{}-{}",
                        exp.name,
                        stem,
                        controller.as_str(),
                        feedback.as_str()
                    );
                    e.name = name.clone();
                    bases.push((base_path.clone(), e, name));
                }
            }
        }
    } else {
        for (index, rel) in c.experiments.iter().enumerate() {
            let key = format!("campaign.experiments[{index}]");
            let (p, exp) = load_experiment(path, &key, rel)?;
            let name = exp.name.clone();
            bases.push((p, exp, name));
        }
    }
    let mut runs = Vec::new();
    for (source, exp, name) in bases {
        let seed = c.seed.unwrap_or(exp.seed);
        for repeat in 0..c.repeats {
            let mut e = exp.clone();
            e.seed = repeat_seed(seed, repeat).ok_or_else(|| ConfigError::Invalid {
                path: path.to_owned(),
                key: "campaign.repeats".into(),
                reason: format!(
                    "{} repeats of `{name}` need the seeds {seed} to {seed} + {}, above the \
                     largest seed {MAX_SEED}",
                    c.repeats,
                    c.repeats - 1
                ),
            })?;
            if let Some(d) = c.duration_s {
                e.duration_s = Some(d);
            }
            let run_name = if c.repeats > 1 {
                format!("{name}-r{repeat}")
            } else {
                name.clone()
            };
            runs.push(PlannedRun {
                run_name,
                source: source.clone(),
                experiment: e,
                repeat,
            });
        }
    }
    check_unique(path, &runs)?;
    Ok((file, runs))
}

/// Reads the experiment `rel` (relative to the campaign file `campaign`, listed at `key`);
/// a campaign there is refused: campaigns do not nest.
fn load_experiment(
    campaign: &Path,
    key: &str,
    rel: &Path,
) -> Result<(PathBuf, ExperimentFile), ConfigError> {
    let path = relative_to(campaign, rel);
    if is_campaign(&path)? {
        let what = if same_file(&path, campaign) {
            "this campaign itself"
        } else {
            "itself a campaign"
        };
        return Err(ConfigError::Invalid {
            path: campaign.to_owned(),
            key: key.to_owned(),
            reason: format!(
                "campaigns do not nest: {:?} is {what}; list its experiments instead",
                rel.display().to_string()
            ),
        });
    }
    let experiment = load_validated(&path)?;
    Ok((path, experiment))
}

/// Whether two paths name the same file (compared canonical; lexically when that fails).
fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

fn check_unique(path: &Path, runs: &[PlannedRun]) -> Result<(), ConfigError> {
    let mut names: Vec<&str> = runs.iter().map(|r| r.run_name.as_str()).collect();
    names.sort_unstable();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(ConfigError::Invalid {
            path: path.to_owned(),
            key: "campaign.experiments".into(),
            reason: format!("two runs are both named `{}`", w[0]),
        });
    }
    Ok(())
}

fn non_empty_or<T: Copy>(list: &[T], fallback: T) -> Vec<T> {
    if list.is_empty() {
        vec![fallback]
    } else {
        list.to_vec()
    }
}

fn stem_of(p: &Path) -> String {
    p.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "profile".into())
}

/// Profiles of a product are relative to the campaign file; the run's experiment keeps paths
/// relative to the base file, so store them absolute.
fn absolute(p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_owned()
    } else {
        std::env::current_dir()
            .map(|d| d.join(p))
            .unwrap_or_else(|_| p.to_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("rig-campaign-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    const EXP: &str = "name = \"a\"\nprofile = \"w/p.csv\"\ncontroller = \"catenary\"\nfeedback = \"mocap\"\nseed = 10\n";

    #[test]
    fn list_with_repeats_and_overrides() {
        let dir = scratch("list");
        write(&dir, "a.toml", EXP);
        write(&dir, "b.toml", &EXP.replace("\"a\"", "\"b\""));
        let c = write(
            &dir,
            "c.toml",
            "[campaign]\nname = \"c\"\nexperiments = [\"a.toml\", \"b.toml\"]\nrepeats = 2\nduration_s = 5.0\n",
        );
        assert!(is_campaign(&c).unwrap());
        let (_, runs) = expand(&c).unwrap();
        let names: Vec<_> = runs.iter().map(|r| r.run_name.as_str()).collect();
        assert_eq!(names, ["a-r0", "a-r1", "b-r0", "b-r1"]);
        let seeds: Vec<_> = runs.iter().map(|r| r.experiment.seed).collect();
        assert_eq!(seeds, [10, 11, 10, 11]);
        assert!(runs.iter().all(|r| r.experiment.duration_s == Some(5.0)));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn repeats_past_the_largest_seed_are_refused() {
        let dir = scratch("seeds");
        write(&dir, "a.toml", EXP);
        let c = write(
            &dir,
            "c.toml",
            &format!(
                "[campaign]\nname = \"c\"\nexperiments = [\"a.toml\"]\nrepeats = 3\nseed = {}\n",
                MAX_SEED - 2
            ),
        );
        let (_, runs) = expand(&c).unwrap();
        let seeds: Vec<_> = runs.iter().map(|r| r.experiment.seed).collect();
        assert_eq!(seeds, [MAX_SEED - 2, MAX_SEED - 1, MAX_SEED]);
        let c = write(
            &dir,
            "c.toml",
            &format!(
                "[campaign]\nname = \"c\"\nexperiments = [\"a.toml\"]\nrepeats = 3\nseed = {}\n",
                MAX_SEED - 1
            ),
        );
        let err = expand(&c).unwrap_err().to_string();
        assert!(
            err.contains("c.toml: key `campaign.repeats`") && err.contains("largest seed"),
            "{err}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn product_expands_every_combination() {
        let dir = scratch("product");
        write(&dir, "a.toml", EXP);
        let c = write(
            &dir,
            "c.toml",
            "[campaign]\nname = \"c\"\nbase = \"a.toml\"\nprofiles = [\"w/x.csv\", \"w/y.csv\"]\ncontrollers = [\"catenary\", \"taut\"]\nseed = 3\n",
        );
        let (_, runs) = expand(&c).unwrap();
        let names: Vec<_> = runs.iter().map(|r| r.run_name.clone()).collect();
        assert_eq!(
            names,
            [
                "a-x-catenary-mocap",
                "a-x-taut-mocap",
                "a-y-catenary-mocap",
                "a-y-taut-mocap"
            ]
        );
        assert!(runs.iter().all(|r| r.experiment.seed == 3));
        assert!(runs[2].experiment.profile.ends_with("w/y.csv"));
        assert_eq!(runs[1].experiment.controller, ControllerKind::Taut);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_campaigns_name_the_key() {
        let dir = scratch("bad");
        write(&dir, "a.toml", EXP);
        let cases = [
            ("[campaign]\nname = \"c\"\n", "campaign.experiments"),
            (
                "[campaign]\nname = \"c\"\nexperiments = [\"a.toml\"]\nrepeats = 0\n",
                "campaign.repeats",
            ),
            (
                "[campaign]\nname = \"c\"\nexperiments = [\"a.toml\", \"a.toml\"]\n",
                "campaign.experiments",
            ),
            (
                "[campaign]\nname = \"c\"\nexperiments = [\"a.toml\"]\nbase = \"a.toml\"\n",
                "campaign.base",
            ),
        ];
        for (text, key) in cases {
            let c = write(&dir, "c.toml", text);
            let err = expand(&c).unwrap_err().to_string();
            assert!(
                err.contains(&format!("`{key}`")) && err.contains("c.toml"),
                "{text}: {err}"
            );
        }
        // Campaigns do not nest: neither itself nor another, as a list entry or as a base.
        write(
            &dir,
            "other.toml",
            "[campaign]\nname = \"o\"\nexperiments = [\"a.toml\"]\n",
        );
        let cases = [
            (
                "experiments = [\"a.toml\", \"other.toml\"]",
                "campaign.experiments[1]",
                "\"other.toml\" is itself a campaign",
            ),
            (
                "experiments = [\"c.toml\"]",
                "campaign.experiments[0]",
                "\"c.toml\" is this campaign itself",
            ),
            (
                "base = \"other.toml\"",
                "campaign.base",
                "\"other.toml\" is itself a campaign",
            ),
        ];
        for (list, key, what) in cases {
            let c = write(
                &dir,
                "c.toml",
                &format!("[campaign]\nname = \"c\"\n{list}\n"),
            );
            let err = expand(&c).unwrap_err().to_string();
            assert!(
                err.contains("c.toml: key `")
                    && err.contains(&format!("`{key}`: campaigns do not nest: {what}")),
                "{list}: {err}"
            );
        }
        let c = write(
            &dir,
            "c.toml",
            "[campaign]\nname = \"c\"\nexperiments = [\"missing.toml\"]\n",
        );
        let err = expand(&c).unwrap_err().to_string();
        assert!(err.contains("missing.toml"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
