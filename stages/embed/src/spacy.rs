//! A spaCy model folder's `tok2vec` pipeline in memory: its files decoded
//! (thinc's msgpack weights, the tokenizer rules, the norm table), the
//! architecture checked against the one [`super::tok2vec`] implements.
//! The caller reads the files; this module only decodes bytes.

use std::collections::{BTreeMap, HashMap};
use std::io::Cursor;

use rmpv::Value;

use super::lexeme::{Norms, features};
use super::tok2vec::{HashEmbed, MaxoutNorm, Tok2Vec};
use super::tokenizer::{ChunkCache, Token, Tokenizer, TokenizerRules};
use super::{EmbedError, WIDTH};

/// Texts per network pass (spaCy's default `nlp.batch_size` for this model).
pub const BATCH: usize = 256;

/// The files of a model folder this module reads, as bytes.
pub struct SpacyFiles {
    /// `config.cfg`
    pub config: String,
    /// `meta.json` (name and version, for messages and manifests)
    pub meta: String,
    /// `tok2vec/model`
    pub tok2vec: Vec<u8>,
    /// `tokenizer`
    pub tokenizer: Vec<u8>,
    /// `vocab/lookups.bin`
    pub lookups: Vec<u8>,
}

impl SpacyFiles {
    /// The paths, relative to the model folder, in field order.
    pub const PATHS: [&'static str; 5] = [
        "config.cfg",
        "meta.json",
        "tok2vec/model",
        "tokenizer",
        "vocab/lookups.bin",
    ];
}

/// A text's tokens and their `doc.tensor` rows.
#[derive(Debug, Clone)]
pub struct SpacyDoc {
    pub tokens: Vec<Token>,
    /// tokens x [`WIDTH`], row-major.
    pub tensor: Vec<f32>,
}

/// spaCy's tokenizer, norms and tok2vec network.
pub struct SpacyModel {
    /// "en_core_web_sm 3.8.0" (from meta.json).
    pub name: String,
    tokenizer: Tokenizer,
    norms: Norms,
    net: Tok2Vec,
}

impl SpacyModel {
    pub fn from_files(files: &SpacyFiles) -> Result<Self, EmbedError> {
        check_config(&files.config)?;
        let meta: serde_json::Value = serde_json::from_str(&files.meta)
            .map_err(|e| EmbedError::Model(format!("meta.json: {e}")))?;
        let field = |k: &str| meta.get(k).and_then(|v| v.as_str()).unwrap_or("?");
        let name = format!("{}_{} {}", field("lang"), field("name"), field("version"));
        let rules = decode_tokenizer(&files.tokenizer)?;
        Ok(SpacyModel {
            name,
            tokenizer: Tokenizer::new(&rules)?,
            norms: Norms::new(decode_norms(&files.lookups)?),
            net: decode_tok2vec(&files.tok2vec)?,
        })
    }

    pub fn tokenize(&self, text: &str) -> Vec<Token> {
        self.tokenizer.tokenize(text)
    }

    /// A token's NORM (its special case's, else the lexeme's).
    pub fn norm(&self, text: &str, token: &Token) -> String {
        token
            .norm
            .clone()
            .unwrap_or_else(|| self.norms.norm(token.text(text)))
    }

    /// `nlp(text)` with only the tokenizer and `tok2vec`: tokens and `doc.tensor`.
    pub fn embed(&self, text: &str) -> SpacyDoc {
        self.embed_batch(&[text]).pop().expect("one doc")
    }

    /// [`Self::embed`] of each text, in batches of [`BATCH`] as
    /// `nlp.pipe` runs them (distinct chunks tokenized once per batch, one
    /// network pass per batch). Each doc's numbers are those of
    /// [`Self::embed`].
    pub fn embed_batch(&self, texts: &[&str]) -> Vec<SpacyDoc> {
        let mut out = Vec::with_capacity(texts.len());
        let mut cache = ChunkCache::new();
        for batch in texts.chunks(BATCH) {
            let tokens: Vec<Vec<Token>> = batch
                .iter()
                .map(|t| self.tokenizer.tokenize_cached(t, &mut cache))
                .collect();
            let feats: Vec<Vec<[u64; 6]>> = batch
                .iter()
                .zip(&tokens)
                .map(|(text, toks)| {
                    toks.iter()
                        .map(|t| features(t.text(text), &self.norm(text, t), t.whitespace))
                        .collect()
                })
                .collect();
            let refs: Vec<&[[u64; 6]]> = feats.iter().map(Vec::as_slice).collect();
            let tensors = self.net.forward_batch(&refs);
            out.extend(
                tokens
                    .into_iter()
                    .zip(tensors)
                    .map(|(tokens, tensor)| SpacyDoc { tokens, tensor }),
            );
        }
        out
    }
}

/// The tok2vec component's architecture, as `config.cfg` states it.
fn check_config(cfg: &str) -> Result<(), EmbedError> {
    let mut section = "";
    let mut seen: HashMap<String, String> = HashMap::new();
    for line in cfg.lines().map(str::trim) {
        if let Some(s) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = s;
            continue;
        }
        if let Some((k, v)) = line.split_once('=')
            && section.starts_with("components.tok2vec.model")
        {
            seen.insert(format!("{section}:{}", k.trim()), v.trim().to_string());
        }
    }
    let want = [
        (
            "components.tok2vec.model:@architectures",
            "\"spacy.Tok2Vec.v2\"",
        ),
        (
            "components.tok2vec.model.embed:@architectures",
            "\"spacy.MultiHashEmbed.v2\"",
        ),
        (
            "components.tok2vec.model.embed:attrs",
            "[\"NORM\",\"PREFIX\",\"SUFFIX\",\"SHAPE\",\"SPACY\",\"IS_SPACE\"]",
        ),
        (
            "components.tok2vec.model.embed:include_static_vectors",
            "false",
        ),
        (
            "components.tok2vec.model.encode:@architectures",
            "\"spacy.MaxoutWindowEncoder.v2\"",
        ),
        ("components.tok2vec.model.encode:width", "96"),
        ("components.tok2vec.model.encode:window_size", "1"),
    ];
    for (key, value) in want {
        let got = seen.get(key).map(String::as_str).unwrap_or("(missing)");
        if got.replace(' ', "") != value {
            return Err(EmbedError::Model(format!(
                "config.cfg: [{}] {} = {got}, but this implementation computes {value} \
                 (spaCy's en_core_web_sm 3.x tok2vec)",
                key.split(':').next().unwrap_or(key),
                key.split(':').nth(1).unwrap_or(""),
            )));
        }
    }
    Ok(())
}

fn decode(bytes: &[u8], what: &str) -> Result<Value, EmbedError> {
    rmpv::decode::read_value(&mut Cursor::new(bytes))
        .map_err(|e| EmbedError::Model(format!("{what}: not msgpack: {e}")))
}

/// `map[key]`, for string or byte-string keys.
fn get<'v>(map: &'v Value, key: &str) -> Option<&'v Value> {
    map.as_map()?.iter().find_map(|(k, v)| {
        let hit = match k {
            Value::String(s) => s.as_str() == Some(key),
            Value::Binary(b) => b.as_slice() == key.as_bytes(),
            _ => false,
        };
        hit.then_some(v)
    })
}

fn need<'v>(map: &'v Value, key: &str, what: &str) -> Result<&'v Value, EmbedError> {
    get(map, key).ok_or_else(|| EmbedError::Model(format!("{what}: no field {key:?}")))
}

fn string(v: &Value) -> Option<String> {
    match v {
        Value::String(s) => s.as_str().map(str::to_string),
        Value::Binary(b) => String::from_utf8(b.clone()).ok(),
        _ => None,
    }
}

/// A thinc attr: a msgpack value stored as msgpack bytes.
fn attr(attrs: &Value, key: &str) -> Option<Value> {
    match get(attrs, key)? {
        Value::Binary(b) => rmpv::decode::read_value(&mut Cursor::new(b.as_slice())).ok(),
        v => Some(v.clone()),
    }
}

/// A msgpack-numpy float32 array: its shape and values.
fn f32_array(v: &Value, what: &str) -> Result<(Vec<usize>, Vec<f32>), EmbedError> {
    let bad = |why: &str| EmbedError::Model(format!("{what}: {why}"));
    let dtype = get(v, "type").and_then(string).unwrap_or_default();
    if dtype != "<f4" {
        return Err(bad(&format!("array of type {dtype:?}, expected <f4")));
    }
    let shape: Vec<usize> = get(v, "shape")
        .and_then(Value::as_array)
        .ok_or_else(|| bad("array without a shape"))?
        .iter()
        .map(|d| d.as_u64().map(|d| d as usize))
        .collect::<Option<_>>()
        .ok_or_else(|| bad("bad shape"))?;
    let data = match get(v, "data") {
        Some(Value::Binary(b)) => b,
        _ => return Err(bad("array without data")),
    };
    let n: usize = shape.iter().product();
    if data.len() != 4 * n {
        return Err(bad(&format!("{} bytes for shape {shape:?}", data.len())));
    }
    let values = data
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
        .collect();
    Ok((shape, values))
}

/// The expected node of the whole network: thinc names a model by its layers.
const TOK2VEC_NAME: &str = "extract_features>>list2ragged>>with_array(ints-getitem>>hashembed|ints-getitem>>hashembed|ints-getitem>>hashembed|ints-getitem>>hashembed|ints-getitem>>hashembed|ints-getitem>>hashembed)>>with_array(maxout>>layernorm>>dropout)>>ragged2list>>with_array(residual(expand_window>>maxout>>layernorm>>dropout)>>residual(expand_window>>maxout>>layernorm>>dropout)>>residual(expand_window>>maxout>>layernorm>>dropout)>>residual(expand_window>>maxout>>layernorm>>dropout))";

/// `tok2vec/model` (thinc `Model.to_bytes`): nodes, attrs and params by node.
fn decode_tok2vec(bytes: &[u8]) -> Result<Tok2Vec, EmbedError> {
    let what = "tok2vec/model";
    let bad = |why: String| EmbedError::Model(format!("{what}: {why}"));
    let root = decode(bytes, what)?;
    let list = |k: &str| -> Result<&Vec<Value>, EmbedError> {
        need(&root, k, what)?
            .as_array()
            .ok_or_else(|| bad(format!("{k} is not a list")))
    };
    let (nodes, attrs, params) = (list("nodes")?, list("attrs")?, list("params")?);
    if nodes.len() != attrs.len() || nodes.len() != params.len() {
        return Err(bad("nodes, attrs and params differ in length".into()));
    }
    let name = |i: usize| get(&nodes[i], "name").and_then(string).unwrap_or_default();
    if nodes.is_empty() || name(0) != TOK2VEC_NAME {
        return Err(bad(format!(
            "the network is {:?}; this implementation computes spaCy's Tok2Vec.v2 with \
             MultiHashEmbed.v2 (6 attributes) and MaxoutWindowEncoder.v2 (depth 4)",
            if nodes.is_empty() {
                String::new()
            } else {
                name(0)
            }
        )));
    }
    let dim = |i: usize, k: &str| {
        get(&nodes[i], "dims")
            .and_then(|d| get(d, k))
            .and_then(Value::as_u64)
            .map(|v| v as usize)
    };
    let param = |i: usize, k: &str| -> Result<(Vec<usize>, Vec<f32>), EmbedError> {
        f32_array(
            get(&params[i], k).ok_or_else(|| bad(format!("node {i} has no param {k}")))?,
            &format!("{what} node {i} param {k}"),
        )
    };
    let columns = (0..nodes.len())
        .find(|&i| name(i) == "extract_features")
        .and_then(|i| attr(&attrs[i], "columns"))
        .and_then(|v| {
            v.as_array()
                .map(|a| a.iter().filter_map(string).collect::<Vec<_>>())
        })
        .unwrap_or_default();
    if columns != ["NORM", "PREFIX", "SUFFIX", "SHAPE", "SPACY", "IS_SPACE"] {
        return Err(bad(format!(
            "features {columns:?}, expected NORM PREFIX SUFFIX SHAPE SPACY IS_SPACE"
        )));
    }
    let mut embeds = Vec::new();
    let (mut maxouts, mut norms) = (Vec::new(), Vec::new());
    for (i, node_attrs) in attrs.iter().enumerate() {
        match name(i).as_str() {
            "hashembed" => {
                let (shape, table) = param(i, "E")?;
                let seed = attr(node_attrs, "seed").and_then(|v| v.as_u64());
                let column = attr(node_attrs, "column").and_then(|v| v.as_u64());
                match (seed, column) {
                    (Some(seed), Some(c))
                        if c as usize == embeds.len() && shape.len() == 2 && shape[1] == WIDTH =>
                    {
                        embeds.push(HashEmbed {
                            rows: shape[0],
                            seed: seed as u32,
                            table,
                        })
                    }
                    _ => {
                        return Err(bad(format!(
                            "hash embedding node {i}: unexpected seed/column/shape {shape:?}"
                        )));
                    }
                }
            }
            "maxout" => {
                let (ws, w) = param(i, "W")?;
                let (_, b) = param(i, "b")?;
                if ws.len() != 3 || ws[0] != WIDTH || dim(i, "nP") != Some(ws[1]) {
                    return Err(bad(format!("maxout node {i}: W of shape {ws:?}")));
                }
                maxouts.push((ws, w, b));
            }
            "layernorm" => {
                let (_, g) = param(i, "G")?;
                let (_, b) = param(i, "b")?;
                if g.len() != WIDTH || b.len() != WIDTH {
                    return Err(bad(format!("layernorm node {i}: width {}", g.len())));
                }
                norms.push((g, b));
            }
            _ => {}
        }
    }
    if embeds.len() != 6 || maxouts.len() != 5 || norms.len() != 5 {
        return Err(bad(format!(
            "{} hash tables, {} maxout and {} layernorm layers; expected 6, 5, 5",
            embeds.len(),
            maxouts.len(),
            norms.len()
        )));
    }
    let mut layers: Vec<MaxoutNorm> = maxouts
        .into_iter()
        .zip(norms)
        .map(|((ws, w, b), (gain, bias))| {
            MaxoutNorm {
                n_out: ws[0],
                n_pieces: ws[1],
                n_in: ws[2],
                w,
                b,
                gain,
                bias,
            }
            .piece_major()
        })
        .collect();
    let mix = layers.remove(0);
    if mix.n_in != 6 * WIDTH || layers.iter().any(|l| l.n_in != 3 * WIDTH) {
        return Err(bad("layer input widths differ from 576 / 288".into()));
    }
    Ok(Tok2Vec::new(WIDTH, embeds, mix, layers))
}

/// `tokenizer` (spaCy `Tokenizer.to_bytes`).
fn decode_tokenizer(bytes: &[u8]) -> Result<TokenizerRules, EmbedError> {
    let what = "tokenizer";
    let root = decode(bytes, what)?;
    let pattern = |k: &str| get(&root, k).and_then(string);
    let mut exceptions = BTreeMap::new();
    if let Some(map) = get(&root, "exceptions").and_then(Value::as_map) {
        for (chunk, pieces) in map {
            let chunk = string(chunk).ok_or_else(|| {
                EmbedError::Model(format!("{what}: a special case key is not text"))
            })?;
            let pieces = pieces
                .as_array()
                .ok_or_else(|| {
                    EmbedError::Model(format!("{what}: special case {chunk:?} is not a list"))
                })?
                .iter()
                .map(|p| {
                    // Attribute ids: ORTH 65, NORM 67.
                    let by_id = |id: u64| {
                        p.as_map()?
                            .iter()
                            .find(|(k, _)| k.as_u64() == Some(id))
                            .and_then(|(_, v)| string(v))
                    };
                    by_id(65).map(|orth| (orth, by_id(67)))
                })
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| {
                    EmbedError::Model(format!(
                        "{what}: special case {chunk:?} has a piece without ORTH"
                    ))
                })?;
            exceptions.insert(chunk, pieces);
        }
    }
    Ok(TokenizerRules {
        prefix_search: pattern("prefix_search"),
        suffix_search: pattern("suffix_search"),
        infix_finditer: pattern("infix_finditer"),
        token_match: pattern("token_match"),
        url_match: pattern("url_match"),
        exceptions,
        faster_heuristics: get(&root, "faster_heuristics")
            .and_then(Value::as_bool)
            .unwrap_or(true),
    })
}

/// `vocab/lookups.bin`: the `lexeme_norm` table (string id -> norm).
fn decode_norms(bytes: &[u8]) -> Result<HashMap<u64, String>, EmbedError> {
    let root = decode(bytes, "vocab/lookups.bin")?;
    let mut table = HashMap::new();
    if let Some(map) = get(&root, "lexeme_norm").and_then(Value::as_map) {
        for (k, v) in map {
            if let (Some(k), Some(v)) = (k.as_u64(), string(v)) {
                table.insert(k, v);
            }
        }
    }
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONFIG: &str = "[components.tok2vec.model]\n@architectures = \"spacy.Tok2Vec.v2\"\n\
        [components.tok2vec.model.embed]\n@architectures = \"spacy.MultiHashEmbed.v2\"\n\
        width = ${components.tok2vec.model.encode:width}\n\
        attrs = [\"NORM\",\"PREFIX\",\"SUFFIX\",\"SHAPE\",\"SPACY\",\"IS_SPACE\"]\n\
        rows = [5000,1000,2500,2500,50,50]\ninclude_static_vectors = false\n\
        [components.tok2vec.model.encode]\n@architectures = \"spacy.MaxoutWindowEncoder.v2\"\n\
        width = 96\ndepth = 4\nwindow_size = 1\nmaxout_pieces = 3\n";

    #[test]
    fn a_model_of_another_architecture_is_refused_naming_the_setting() {
        check_config(CONFIG).unwrap();
        let e = check_config(&CONFIG.replace("width = 96", "width = 128"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("components.tok2vec.model.encode") && e.contains("128"),
            "{e}"
        );
        let e = check_config(&CONFIG.replace(
            "include_static_vectors = false",
            "include_static_vectors = true",
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("include_static_vectors"), "{e}");
        let e = check_config(&CONFIG.replace(
            "spacy.Tok2Vec.v2",
            "spacy-transformers.TransformerListener.v1",
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("TransformerListener"), "{e}");
        assert!(
            decode_tok2vec(b"\x80").is_err(),
            "an empty msgpack map is no network"
        );
    }
}
