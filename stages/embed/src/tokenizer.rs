//! spaCy's rule-based tokenizer (spacy/tokenizer.pyx, v3.8), driven by a
//! model's own `tokenizer` file: whitespace splitting, special cases
//! ("don't" -> "do" "n't"), prefixes, suffixes, infixes, the URL matcher,
//! and the final special-case pass over the tokens (the phrase matcher).
//! Offsets are bytes here; [`Token::char_start`] gives spaCy's `idx`.

use std::collections::{BTreeMap, HashMap, HashSet};

use fancy_regex::Regex;

use super::EmbedError;
use super::lexeme::py_isspace;

/// One token of a text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Token {
    /// Byte range in the text.
    pub start: usize,
    pub end: usize,
    /// Followed by one space (spaCy's `whitespace_`).
    pub whitespace: bool,
    /// NORM set by a special case (e.g. "n't" -> "not"); else the lexeme's.
    pub norm: Option<String>,
}

impl Token {
    pub fn text<'t>(&self, text: &'t str) -> &'t str {
        &text[self.start..self.end]
    }

    /// spaCy's `token.idx`: the offset in characters.
    pub fn char_start(&self, text: &str) -> usize {
        text[..self.start].chars().count()
    }
}

/// A special case's token: its text and the NORM it sets.
#[derive(Debug, Clone)]
struct Piece {
    orth: String,
    norm: Option<String>,
}

/// The tokenizer's rules, compiled.
pub struct Tokenizer {
    prefix: Option<Regex>,
    suffix: Option<Regex>,
    infix: Option<Regex>,
    url: Option<Regex>,
    /// Chunk -> its tokens.
    specials: HashMap<String, Vec<Piece>>,
    /// Token texts -> the special case they spell, for the specials that the
    /// affix rules would split (spaCy's `_special_matcher`).
    matcher: HashMap<Vec<String>, String>,
    /// The first token of every matcher pattern: most tokens start none.
    matcher_first: HashSet<String>,
    longest_pattern: usize,
}

/// Tokens of chunks already seen (byte ranges relative to the chunk), as
/// spaCy caches them: a batch of texts tokenizes each distinct word once.
pub type ChunkCache = HashMap<String, Vec<Token>>;

/// The rule strings of a `tokenizer` file (attribute ids: ORTH 65, NORM 67).
pub struct TokenizerRules {
    pub prefix_search: Option<String>,
    pub suffix_search: Option<String>,
    pub infix_finditer: Option<String>,
    pub token_match: Option<String>,
    pub url_match: Option<String>,
    /// Special cases: chunk -> [(ORTH, NORM)].
    pub exceptions: BTreeMap<String, Vec<(String, Option<String>)>>,
    pub faster_heuristics: bool,
}

fn compile(what: &str, pattern: &Option<String>) -> Result<Option<Regex>, EmbedError> {
    pattern
        .as_deref()
        .map(|p| Regex::new(p).map_err(|e| EmbedError::Model(format!("tokenizer {what}: {e}"))))
        .transpose()
}

impl Tokenizer {
    pub fn new(rules: &TokenizerRules) -> Result<Self, EmbedError> {
        if rules.token_match.is_some() {
            // en_core_web_sm has none; a model with one would need it honoured.
            return Err(EmbedError::Model(
                "tokenizer has a token_match rule, which this implementation does not support"
                    .into(),
            ));
        }
        let mut tok = Tokenizer {
            prefix: compile("prefix_search", &rules.prefix_search)?,
            suffix: compile("suffix_search", &rules.suffix_search)?,
            infix: compile("infix_finditer", &rules.infix_finditer)?,
            url: compile("url_match", &rules.url_match)?,
            specials: HashMap::new(),
            matcher: HashMap::new(),
            matcher_first: HashSet::new(),
            longest_pattern: 0,
        };
        for (chunk, pieces) in &rules.exceptions {
            let orth: String = pieces.iter().map(|(o, _)| o.as_str()).collect();
            if orth != *chunk {
                return Err(EmbedError::Model(format!(
                    "tokenizer special case {chunk:?}: its pieces spell {orth:?}"
                )));
            }
            let pieces = pieces
                .iter()
                .map(|(orth, norm)| Piece {
                    orth: orth.clone(),
                    norm: norm.clone(),
                })
                .collect();
            tok.specials.insert(chunk.clone(), pieces);
        }
        // spaCy adds a special case to the phrase matcher when the affix
        // rules would split it (or always, without faster_heuristics).
        for chunk in rules.exceptions.keys() {
            let split = tok.find_prefix(chunk) > 0
                || tok.find_suffix(chunk) > 0
                || !tok.find_infix(chunk).is_empty()
                || chunk.contains(' ');
            if !rules.faster_heuristics || split {
                let pattern: Vec<String> = tok
                    .tokenize_affixes(chunk, false, None)
                    .iter()
                    .map(|t| t.text(chunk).to_string())
                    .collect();
                tok.longest_pattern = tok.longest_pattern.max(pattern.len());
                if let Some(first) = pattern.first() {
                    tok.matcher_first.insert(first.clone());
                }
                tok.matcher.insert(pattern, chunk.clone());
            }
        }
        Ok(tok)
    }

    /// The tokens of `text`, as `nlp.tokenizer(text)` gives them.
    pub fn tokenize(&self, text: &str) -> Vec<Token> {
        self.tokenize_cached(text, &mut ChunkCache::new())
    }

    /// [`Self::tokenize`], reusing (and filling) `cache`.
    pub fn tokenize_cached(&self, text: &str, cache: &mut ChunkCache) -> Vec<Token> {
        let mut tokens = self.tokenize_affixes(text, true, Some(cache));
        self.apply_special_cases(text, &mut tokens);
        tokens
    }

    /// The length of the prefix to split off (spaCy takes the match's
    /// length, wherever it starts); 0 when none, or when the length would
    /// not cut the string between characters (a rule not anchored at ^).
    fn find_prefix(&self, s: &str) -> usize {
        match &self.prefix {
            Some(r) => r
                .find(s)
                .ok()
                .flatten()
                .map(|m| m.end() - m.start())
                .filter(|&n| s.is_char_boundary(n))
                .unwrap_or(0),
            None => 0,
        }
    }

    /// The length of the suffix to split off, as [`Self::find_prefix`].
    fn find_suffix(&self, s: &str) -> usize {
        match &self.suffix {
            Some(r) => r
                .find(s)
                .ok()
                .flatten()
                .map(|m| m.end() - m.start())
                .filter(|&n| s.is_char_boundary(s.len() - n))
                .unwrap_or(0),
            None => 0,
        }
    }

    fn find_infix(&self, s: &str) -> Vec<(usize, usize)> {
        match &self.infix {
            Some(r) => r
                .find_iter(s)
                .filter_map(|m| m.ok())
                .map(|m| (m.start(), m.end()))
                .collect(),
            None => Vec::new(),
        }
    }

    fn is_url(&self, s: &str) -> bool {
        self.url
            .as_ref()
            .is_some_and(|r| r.find(s).ok().flatten().is_some_and(|m| m.start() == 0))
    }

    /// Whitespace splitting, then affixes and special cases per chunk
    /// (`_tokenize_affixes`). Runs of whitespace other than one space
    /// become tokens of their own.
    fn tokenize_affixes(
        &self,
        text: &str,
        with_specials: bool,
        mut cache: Option<&mut ChunkCache>,
    ) -> Vec<Token> {
        let mut tokens: Vec<Token> = Vec::new();
        let Some(first) = text.chars().next() else {
            return tokens;
        };
        let mut in_ws = py_isspace(first);
        let mut start = 0;
        for (i, c) in text.char_indices() {
            if py_isspace(c) != in_ws {
                if start < i {
                    self.cached_chunk(
                        text,
                        start,
                        i,
                        with_specials,
                        cache.as_deref_mut(),
                        &mut tokens,
                    );
                }
                if c == ' ' {
                    if let Some(last) = tokens.last_mut() {
                        last.whitespace = true;
                    }
                    start = i + 1;
                } else {
                    start = i;
                }
                in_ws = !in_ws;
            }
        }
        if start < text.len() {
            self.cached_chunk(text, start, text.len(), with_specials, cache, &mut tokens);
            if let Some(last) = tokens.last_mut() {
                last.whitespace = text.ends_with(' ') && !in_ws;
            }
        }
        tokens
    }

    /// [`Self::tokenize_chunk`] through the cache.
    fn cached_chunk(
        &self,
        text: &str,
        start: usize,
        end: usize,
        with_specials: bool,
        cache: Option<&mut ChunkCache>,
        tokens: &mut Vec<Token>,
    ) {
        let Some(cache) = cache else {
            return self.tokenize_chunk(text, start, end, with_specials, tokens);
        };
        let chunk = &text[start..end];
        if let Some(hit) = cache.get(chunk) {
            tokens.extend(hit.iter().map(|t| Token {
                start: t.start + start,
                end: t.end + start,
                whitespace: false,
                norm: t.norm.clone(),
            }));
            return;
        }
        let from = tokens.len();
        self.tokenize_chunk(text, start, end, with_specials, tokens);
        let relative = tokens[from..]
            .iter()
            .map(|t| Token {
                start: t.start - start,
                end: t.end - start,
                whitespace: false,
                norm: t.norm.clone(),
            })
            .collect();
        cache.insert(chunk.to_string(), relative);
    }

    fn push_special(&self, pieces: &[Piece], mut at: usize, tokens: &mut Vec<Token>) {
        for p in pieces {
            tokens.push(Token {
                start: at,
                end: at + p.orth.len(),
                whitespace: false,
                norm: p.norm.clone(),
            });
            at += p.orth.len();
        }
    }

    fn push(start: usize, end: usize, tokens: &mut Vec<Token>) {
        tokens.push(Token {
            start,
            end,
            whitespace: false,
            norm: None,
        });
    }

    /// One whitespace-delimited chunk `text[start..end]` (`_tokenize`).
    fn tokenize_chunk(
        &self,
        text: &str,
        start: usize,
        end: usize,
        with_specials: bool,
        tokens: &mut Vec<Token>,
    ) {
        let chunk = &text[start..end];
        if with_specials && let Some(pieces) = self.specials.get(chunk) {
            self.push_special(pieces, start, tokens);
            return;
        }
        // _split_affixes: peel prefixes and suffixes until nothing changes,
        // stopping early where the rest is a special case.
        let (mut lo, mut hi) = (start, end);
        let mut prefixes: Vec<(usize, usize)> = Vec::new();
        let mut suffixes: Vec<(usize, usize)> = Vec::new();
        let is_special = |s: &str| with_specials && self.specials.contains_key(s);
        let mut last_size = usize::MAX;
        while lo < hi && hi - lo != last_size {
            let s = &text[lo..hi];
            if is_special(s) {
                break;
            }
            last_size = hi - lo;
            let pre = self.find_prefix(s);
            if pre != 0 && lo + pre < hi && is_special(&text[lo + pre..hi]) {
                prefixes.push((lo, lo + pre));
                lo += pre;
                break;
            }
            let suf = self.find_suffix(&text[lo + pre..hi]);
            if suf != 0 && lo < hi - suf && is_special(&text[lo..hi - suf]) {
                suffixes.push((hi - suf, hi));
                hi -= suf;
                break;
            }
            if pre != 0 && suf != 0 && pre + suf <= hi - lo {
                prefixes.push((lo, lo + pre));
                suffixes.push((hi - suf, hi));
                lo += pre;
                hi -= suf;
            } else if pre != 0 {
                prefixes.push((lo, lo + pre));
                lo += pre;
            } else if suf != 0 {
                suffixes.push((hi - suf, hi));
                hi -= suf;
            }
        }
        // _attach_tokens
        for &(a, b) in &prefixes {
            Self::push(a, b, tokens);
        }
        if lo < hi {
            let core = &text[lo..hi];
            if let Some(pieces) = self.specials.get(core).filter(|_| with_specials) {
                self.push_special(pieces, lo, tokens);
            } else if self.is_url(core) {
                Self::push(lo, hi, tokens);
            } else {
                let infixes = self.find_infix(core);
                let mut at = 0;
                for (a, b) in infixes {
                    if a == 0 {
                        continue;
                    }
                    if a != at {
                        Self::push(lo + at, lo + a, tokens);
                    }
                    if a != b {
                        Self::push(lo + a, lo + b, tokens);
                    }
                    at = b;
                }
                if at < core.len() {
                    Self::push(lo + at, hi, tokens);
                }
            }
        }
        for &(a, b) in suffixes.iter().rev() {
            Self::push(a, b, tokens);
        }
    }

    /// The special cases the affix rules split, re-joined where their pieces
    /// appear in a row (`_apply_special_cases`): longest matches first, then
    /// leftmost; a match touching a token already claimed is dropped.
    fn apply_special_cases(&self, text: &str, tokens: &mut Vec<Token>) {
        if self.matcher.is_empty() || tokens.is_empty() {
            return;
        }
        let mut matches: Vec<(usize, usize)> = Vec::new();
        let mut key: Vec<String> = Vec::with_capacity(self.longest_pattern);
        for start in 0..tokens.len() {
            if !self.matcher_first.contains(tokens[start].text(text)) {
                continue;
            }
            key.clear();
            for end in start + 1..=(start + self.longest_pattern).min(tokens.len()) {
                key.push(tokens[end - 1].text(text).to_string());
                if self.matcher.contains_key(&key) {
                    matches.push((start, end));
                }
            }
        }
        if matches.is_empty() {
            return;
        }
        // len_start_cmp, walked from the back: longest first, then leftmost.
        matches.sort_by(|a, b| (b.1 - b.0).cmp(&(a.1 - a.0)).then(a.0.cmp(&b.0)));
        let mut seen = vec![false; tokens.len()];
        let mut kept: Vec<(usize, usize)> = Vec::new();
        for &(s, e) in &matches {
            if !seen[s] && !seen[e - 1] {
                kept.push((s, e));
            }
            seen[s..e].iter_mut().for_each(|x| *x = true);
        }
        kept.sort();
        let mut out: Vec<Token> = Vec::with_capacity(tokens.len());
        let mut i = 0;
        let mut next = kept.iter().peekable();
        while i < tokens.len() {
            match next.peek() {
                Some(&&(s, e)) if s == i => {
                    next.next();
                    let span = &text[tokens[s].start..tokens[e - 1].end];
                    match self.specials.get(span) {
                        Some(pieces) => {
                            let at = out.len();
                            self.push_special(pieces, tokens[s].start, &mut out);
                            out.last_mut().expect("pieces").whitespace = tokens[e - 1].whitespace;
                            debug_assert!(out.len() > at);
                        }
                        None => out.extend_from_slice(&tokens[s..e]),
                    }
                    i = e;
                }
                _ => {
                    out.push(tokens[i].clone());
                    i += 1;
                }
            }
        }
        *tokens = out;
    }
}
