//! LIGGGHTS `compute pair/gran/local`: the columns its keywords give. It writes them in one
//! fixed order (`ComputePairGranLocal::add_pair`), whatever order the command lists them in,
//! and a dump names them only `c_ID[1]` … `c_ID[K]`; so the keywords say what each column
//! holds. Without keywords the compute writes pos, vel, id, force, torque, history and
//! contactArea. `id` is the two particles' ids and a periodicity flag; `force` is the force on
//! the first particle (`delta_F` of its `i_forces`), normal plus tangential, and
//! `force_normal`, `force_tangential` its two parts.

/// The keywords in the order their columns are written, with their widths; `history`'s is the
/// contact model's (3 for `tangential history`), found as what the compute's columns leave.
const KEYWORDS: [(&str, Option<usize>); 15] = [
    ("pos", Some(6)),
    ("vel", Some(6)),
    ("id", Some(3)),
    ("force", Some(3)),
    ("force_normal", Some(3)),
    ("force_tangential", Some(3)),
    ("torque", Some(3)),
    ("torque_normal", Some(3)),
    ("torque_tangential", Some(3)),
    ("history", None),
    ("contactArea", Some(1)),
    ("delta", Some(1)),
    ("contactPoint", Some(3)),
    ("ms_id", Some(2)),
    ("heatFlux", Some(1)),
];

/// What `compute ID all pair/gran/local` with no keyword writes.
pub const DEFAULT: [&str; 7] = [
    "pos",
    "vel",
    "id",
    "force",
    "torque",
    "history",
    "contactArea",
];

/// Where, among a compute's columns (from 0), the ids and forces are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Offsets {
    pub ids: [usize; 2],
    pub force: Force,
}

/// The force's first column, or its normal and tangential parts' first columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Force {
    Total(usize),
    Split(usize, usize),
}

/// An error naming the first of `keywords` that is not one of pair/gran/local's.
pub fn known(keywords: &[&str]) -> Result<(), String> {
    match keywords
        .iter()
        .find(|k| !KEYWORDS.iter().any(|(n, _)| n == *k))
    {
        Some(k) => {
            let names: Vec<&str> = KEYWORDS.iter().map(|k| k.0).collect();
            Err(format!(
                "'{k}' is not a keyword of LIGGGHTS pair/gran/local (its keywords: {})",
                names.join(", ")
            ))
        }
        None => Ok(()),
    }
}

/// The offsets of the compute `keywords` in a compute of `width` columns: an error when a
/// keyword is not one of LIGGGHTS', when the widths do not add up to `width`, or when the ids
/// or the force are not among them.
pub fn offsets(keywords: &[&str], width: usize) -> Result<Offsets, String> {
    known(keywords)?;
    let has = |name: &str| keywords.contains(&name);
    let fixed: usize = KEYWORDS
        .iter()
        .filter(|(n, _)| has(n))
        .filter_map(|(_, w)| *w)
        .sum();
    let history = if has("history") {
        width.checked_sub(fixed)
    } else {
        (width == fixed).then_some(0)
    };
    let Some(history) = history else {
        return Err(format!(
            "the keywords {} give {fixed} columns{}, and the compute has {width}",
            keywords.join(" "),
            if has("history") {
                " and the history's"
            } else {
                ""
            }
        ));
    };
    let mut start = std::collections::HashMap::new();
    let mut at = 0;
    for (name, w) in KEYWORDS.iter().filter(|(n, _)| has(n)) {
        start.insert(*name, at);
        at += w.unwrap_or(history);
    }
    let Some(&id) = start.get("id") else {
        return Err("the keywords have no 'id': the contacts' particles are unknown".into());
    };
    let force = match (
        start.get("force"),
        start.get("force_normal"),
        start.get("force_tangential"),
    ) {
        (_, Some(&n), Some(&t)) => Force::Split(n, t),
        (Some(&f), _, _) => Force::Total(f),
        _ => {
            return Err(
                "the keywords have no 'force' (nor 'force_normal' with 'force_tangential')".into(),
            )
        }
    };
    Ok(Offsets {
        ids: [id, id + 1],
        force,
    })
}

/// The columns `c_ID[1]` … `c_ID[K]` of one compute in `names`: its ID, the position of its
/// first column and K, when every column of the header after an optional leading `index` is
/// that compute's, in order (as `dump … local … c_ID[*]` writes them).
pub fn single_compute(names: &[String]) -> Option<(&str, usize, usize)> {
    let first = usize::from(names.first().is_some_and(|n| n == "index"));
    let id = names.get(first)?.strip_prefix("c_")?.strip_suffix("[1]")?;
    let all = names[first..]
        .iter()
        .enumerate()
        .all(|(k, n)| *n == format!("c_{id}[{}]", k + 1));
    all.then_some((id, first, names.len() - first))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keywords_take_liggghts_order_and_history_takes_what_is_left() {
        // `compute fc all pair/gran/local id pos force`: x1 y1 z1 x2 y2 z2 id1 id2 periodic fx fy fz.
        assert_eq!(
            offsets(&["id", "pos", "force"], 12),
            Ok(Offsets {
                ids: [6, 7],
                force: Force::Total(9)
            })
        );
        // The default: pos 6, vel 6, id 3 at 12, force 3 at 15, torque, 3 history values, area.
        assert_eq!(
            offsets(&DEFAULT, 25),
            Ok(Offsets {
                ids: [12, 13],
                force: Force::Total(15)
            })
        );
        assert_eq!(
            offsets(&["force_tangential", "id", "force_normal"], 9),
            Ok(Offsets {
                ids: [0, 1],
                force: Force::Split(3, 6)
            })
        );
        assert!(offsets(&["id", "force"], 7)
            .unwrap_err()
            .contains("give 6 columns"));
        assert!(offsets(&["pos", "force"], 9)
            .unwrap_err()
            .contains("no 'id'"));
        assert!(offsets(&["id", "forces"], 6)
            .unwrap_err()
            .contains("'forces'"));
    }

    #[test]
    fn a_header_of_one_computes_columns_is_found() {
        let names = |s: &str| s.split(' ').map(String::from).collect::<Vec<_>>();
        assert_eq!(
            single_compute(&names("c_fc[1] c_fc[2] c_fc[3]")),
            Some(("fc", 0, 3))
        );
        assert_eq!(
            single_compute(&names("index c_fc[1] c_fc[2]")),
            Some(("fc", 1, 2))
        );
        assert_eq!(single_compute(&names("c_fc[1] c_fc[3]")), None);
        assert_eq!(single_compute(&names("c_pi[1] c_pf[1]")), None);
    }
}
