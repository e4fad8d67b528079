//! Which case keys may change when a run is resumed from its checkpoint.
//!
//! A resumed run goes on from the stored state, so a key that shaped that
//! state (the specimen, the cell, the material, the heterogeneity, the
//! loading so far) must not change. Keys that only steer what comes next
//! may: the whole `[newton]` table, `[output]` except `history_points`
//! (the history files so far belong to those points), the final strain
//! `loading.axial_strain` (biaxial) or `loading.final_strain` (hydrostatic
//! strain control: every step is the same displacement step, so the run
//! may go further or stop sooner), `name` and `description`.

use crate::case::Case;

/// Keys (dotted; a table name covers all its keys) that may change on resume.
pub const RESUMABLE_KEYS: [&str; 8] = [
    "newton",
    "output.every",
    "output.checkpoint_every",
    "output.snapshot_every",
    "output.snapshot_points",
    "loading.axial_strain",
    "loading.final_strain",
    "description",
];

/// `name` may change too (the folder is given by `--out`).
const ALSO: &str = "name";

fn allowed(key: &str) -> bool {
    key == ALSO
        || RESUMABLE_KEYS
            .iter()
            .any(|k| key == *k || key.starts_with(&format!("{k}.")))
}

/// Dotted keys whose values differ between `a` and `b` (tables recursed,
/// anything else compared whole).
fn diff(prefix: &str, a: Option<&toml::Value>, b: Option<&toml::Value>, out: &mut Vec<String>) {
    match (a, b) {
        (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                diff(&p, x.get(k), y.get(k), out);
            }
        }
        (x, y) if x == y => {}
        _ => out.push(prefix.to_string()),
    }
}

/// Checks that `case` may resume a run whose checkpoint holds `stored`
/// (the case as TOML). Returns the changed keys (all allowed), or an error
/// naming the keys that may not change.
pub fn check_resumable(stored: &str, case: &Case, source: &str) -> anyhow::Result<Vec<String>> {
    let old: toml::Value = toml::from_str(stored).map_err(|e| {
        crate::commands::bad(format!(
            "--resume: the checkpoint's case cannot be read: {e}"
        ))
    })?;
    let new: toml::Value = toml::from_str(&case.to_toml())
        .map_err(|e| crate::commands::bad(format!("--resume: {e}")))?;
    let mut changed = Vec::new();
    diff("", Some(&old), Some(&new), &mut changed);
    let refused: Vec<&String> = changed.iter().filter(|k| !allowed(k)).collect();
    if !refused.is_empty() {
        let list: Vec<String> = refused.iter().map(|k| format!("`{k}`")).collect();
        return Err(crate::commands::bad(format!(
            "--resume: {source} differs from the case the checkpoint was written with in {}; these keys cannot change on resume. Only [newton], [output] (except history_points), loading.axial_strain, loading.final_strain, name and description may; run the edited case into a new --out instead",
            list.join(", ")
        )));
    }
    Ok(changed)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CASE: &str = r#"
[loading]
kind = "biaxial"
confining_pressure = 1e6
axial_strain = 0.01
[cell]
packing = "x.pack"
"#;

    fn parse(text: &str) -> Case {
        Case::parse(text, "c.toml", "c").unwrap()
    }

    #[test]
    fn newton_output_and_final_strain_may_change() {
        let a = parse(CASE);
        let text = CASE.replace("axial_strain = 0.01", "axial_strain = 0.02")
            + "[newton]\nmax_cuts = 8\naccept_unconverged = true\n[output]\nevery = 5\n";
        let b = parse(&text);
        let changed = check_resumable(&a.to_toml(), &b, "c.toml").unwrap();
        assert!(
            changed.contains(&"newton.max_cuts".to_string()),
            "{changed:?}"
        );
        assert!(changed.contains(&"loading.axial_strain".to_string()));
        assert!(changed.contains(&"output.every".to_string()));
    }

    #[test]
    fn final_strain_of_strain_control_may_change_not_the_control() {
        let hydro = CASE
            .replace(
                "kind = \"biaxial\"",
                "kind = \"hydrostatic\"\ncontrol = \"strain\"",
            )
            .replace(
                "axial_strain = 0.01",
                "strain_per_step = 1e-3\nfinal_strain = 0.01",
            );
        let a = parse(&hydro);
        let b = parse(&hydro.replace("final_strain = 0.01", "final_strain = 0.02"));
        assert_eq!(b.steps(), 20);
        let changed = check_resumable(&a.to_toml(), &b, "c.toml").unwrap();
        assert_eq!(changed, vec!["loading.final_strain".to_string()]);
        // Back to the pressure ramp: refused, by name.
        let c = parse(
            &hydro
                .replace("control = \"strain\"", "control = \"pressure\"")
                .replace("final_strain = 0.01", "final_pressure = 2e6\nsteps = 10"),
        );
        let e = check_resumable(&a.to_toml(), &c, "c.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`loading.control`"), "{e}");
    }

    #[test]
    fn other_keys_are_refused_by_name() {
        let a = parse(CASE);
        let b = parse(&CASE.replace("confining_pressure = 1e6", "confining_pressure = 2e6"));
        let e = check_resumable(&a.to_toml(), &b, "c.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("`loading.confining_pressure`"), "{e}");
        assert!(e.contains("[newton]"), "{e}");
    }
}
