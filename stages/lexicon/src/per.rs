//! Phone error rates of predicted against reference pronunciations.

/// Phone error rate of (predicted, reference) pairs: the summed Levenshtein
/// distance between the stress-free phone strings over the summed reference
/// length (0 when the references are all empty).
pub fn phone_error_rate(pairs: &[(Vec<&str>, Vec<&str>)]) -> f64 {
    error_rate(pairs, |p| p.trim_end_matches(['0', '1', '2']))
}

/// Like [`phone_error_rate`] but a phone only matches with the same stress
/// digit.
pub fn phone_error_rate_with_stress(pairs: &[(Vec<&str>, Vec<&str>)]) -> f64 {
    error_rate(pairs, |p| p)
}

fn error_rate(pairs: &[(Vec<&str>, Vec<&str>)], key: impl Fn(&str) -> &str) -> f64 {
    let mut errors = 0usize;
    let mut total = 0usize;
    for (predicted, reference) in pairs {
        let a: Vec<&str> = predicted.iter().map(|p| key(p)).collect();
        let b: Vec<&str> = reference.iter().map(|p| key(p)).collect();
        errors += levenshtein(&a, &b);
        total += b.len();
    }
    if total == 0 {
        0.0
    } else {
        errors as f64 / total as f64
    }
}

fn levenshtein(a: &[&str], b: &[&str]) -> usize {
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, x) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, y) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(x != y);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}
