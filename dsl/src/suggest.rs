//! "Did you mean" suggestions for misspelt names.

/// The candidate closest to `name` by Damerau-Levenshtein distance, if it is close enough
/// (at most 2 edits, and fewer edits than `name` has characters). Ties go to the earlier
/// candidate, so suggestions are deterministic.
pub(crate) fn closest<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        let d = strsim::damerau_levenshtein(name, c);
        if d <= 2 && d < name.chars().count() && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// A help line: "did you mean `x`?" when a close candidate exists, otherwise the list of
/// candidates.
pub(crate) fn did_you_mean(name: &str, candidates: &[&str], what: &str) -> String {
    match closest(name, candidates.iter().copied()) {
        Some(c) => format!("did you mean `{c}`? (known {what}: {})", list(candidates)),
        None => format!("known {what}: {}", list(candidates)),
    }
}

/// `a`, `b`, `c` with backticks.
pub(crate) fn list(items: &[&str]) -> String {
    if items.is_empty() {
        return "none".into();
    }
    items
        .iter()
        .map(|s| format!("`{s}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The plural of a noun phrase ("policy" -> "policies", "process" -> "processes").
pub(crate) fn plural(noun: &str) -> String {
    if let Some(stem) = noun.strip_suffix('y') {
        format!("{stem}ies")
    } else if noun.ends_with('s') {
        format!("{noun}es")
    } else {
        format!("{noun}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_close_names() {
        assert_eq!(closest("gredy", ["greedy", "safegpt"]), Some("greedy"));
        assert_eq!(closest("xyz", ["greedy", "safegpt"]), None);
        assert_eq!(closest("a", ["b"]), None);
    }
}
