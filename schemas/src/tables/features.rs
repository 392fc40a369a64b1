//! The per-frame input tables and their statistics: audio features, text features, word embeddings.

use super::*;

pub const AUDIO_FEATURES: TableDef = TableDef {
    name: "audio_features",
    version: 1,
    status: TableStatus::Stable,
    stage: "audio_features",
    grain: "one row per (sentence, frame)",
    sharding: "one shard per recording",
    doc: "26 MFCCs, F0, energy and their deltas (paper 2.2.2), computed at 100 fps on audio \
          resampled to 16 kHz and averaged over each 5 frames onto the frame grid",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        FRAME,
        FRAME_TIME,
        col(
            "mfcc",
            list_f32,
            false,
            "",
            "MFCC 0..numcep-1 (26 by default), python_speech_features conventions with a Hamming window; coefficient 0 is the log frame energy",
        ),
        col(
            "log_f0",
            f32_,
            false,
            "ln Hz",
            "Natural log of F0 (YIN), interpolated through unvoiced frames; never NaN",
        ),
        col(
            "energy",
            f32_,
            false,
            "ln RMS",
            "Natural log of the RMS of the 25 ms frame (full scale 1), floored at ln 1e-5",
        ),
        col(
            "delta_log_f0",
            f32_,
            false,
            "ln Hz / frame @ 100 fps",
            "Regression delta of log_f0 (N = 2) at 100 fps, averaged like the rest",
        ),
        col(
            "delta_energy",
            f32_,
            false,
            "ln RMS / frame @ 100 fps",
            "Regression delta of energy (N = 2) at 100 fps, averaged like the rest",
        ),
        col(
            "voiced",
            f32_,
            false,
            "",
            "Fraction of the averaged 100 fps frames that were voiced (0..1)",
        ),
    ],
};

pub const AUDIO_STATS: TableDef = TableDef {
    name: "audio_stats",
    version: 1,
    status: TableStatus::Stable,
    stage: "audio_stats",
    grain: "one row per feature dimension",
    sharding: "one shard for the corpus (all.parquet)",
    doc: "Normalisation statistics of audio_features over the frames of the training split",
    columns: &[
        col("feature", utf8, false, "", "Column of audio_features"),
        col(
            "dim",
            i32_,
            false,
            "",
            "Dimension within the column, 0-based (0 for scalar columns)",
        ),
        col(
            "mean",
            f64_,
            false,
            "(feature unit)",
            "Mean over train frames",
        ),
        col(
            "std",
            f64_,
            false,
            "(feature unit)",
            "Population standard deviation over train frames",
        ),
        col(
            "frames",
            i64_,
            false,
            "frames",
            "Train frames the statistics are computed over",
        ),
    ],
};

const fn bme(name: &'static str, doc: &'static str) -> ColumnDef {
    col(name, utf8, true, "", doc)
}
const fn context(name: &'static str, doc: &'static str) -> ColumnDef {
    col(name, utf8, false, "", doc)
}
fn list_bool() -> DataType {
    list_of(DataType::Boolean)
}

pub const TEXT_FEATURES: TableDef = TableDef {
    name: "text_features",
    version: 2,
    status: TableStatus::Stable,
    stage: "text_features",
    grain: "one row per (sentence, frame)",
    sharding: "one shard per recording",
    doc: "Linguistic features per frame (paper Table 1) from the alignments, syllables and word \
          embeddings, as columns; the model's input vector (382 text + 30 audio dimensions, \
          `gesture inspect text_features --layout`) is built from them by the vectoriser. Rows \
          are the frames of every aligned sentence, the same as audio_features and motion. \
          B/M/E: the first element of a unit is B, the last E, the others M, a lone one B. \
          Silence frames (sil, sp) have no word, syllable or phrase: those columns are null",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        FRAME,
        FRAME_TIME,
        col(
            "phone",
            utf8,
            false,
            "",
            "Phone whose aligned interval [start, end) holds the frame instant (41-symbol set; an instant on a boundary belongs to the phone starting there)",
        ),
        context(
            "prev2",
            "Phone two before in the sentence's phone tier; sil beyond its start",
        ),
        context("prev", "Phone before; sil beyond the start"),
        context("next", "Phone after; sil beyond the end"),
        context("next2", "Phone two after; sil beyond the end"),
        col(
            "frame_in_phone",
            utf8,
            false,
            "",
            "B | M | E: the frame among the frames of its phone (one frame: B; two: B, E)",
        ),
        col(
            "word",
            utf8,
            true,
            "",
            "The aligned (normalised) word; null in silence",
        ),
        col(
            "word_index",
            i32_,
            true,
            "",
            "Transcript word (sentences.words, word_embeddings.word_index) the aligned word came from; null in silence or when unknown",
        ),
        col(
            "syllable",
            i32_,
            true,
            "",
            "Index of the syllable in the sentence, 0-based (maximal onset principle); null in silence",
        ),
        col(
            "phrase",
            i32_,
            true,
            "",
            "Index of the phrase in the sentence, 0-based (split at , ; : dashes and pauses >= text_features.phrase_pause_s); null in silence",
        ),
        col(
            "stress",
            i32_,
            true,
            "",
            "Lexical stress 0, 1, 2 of the syllable's vowel; null in silence or for a syllable without a vowel",
        ),
        bme(
            "phone_in_syllable",
            "B | M | E of the phone in its syllable; null in silence",
        ),
        bme("syllable_in_word", "B | M | E of the syllable in its word"),
        bme(
            "syllable_in_phrase",
            "B | M | E of the syllable in its phrase",
        ),
        bme("word_in_phrase", "B | M | E of the word in its phrase"),
        bme(
            "syllable_in_sentence",
            "B | M | E of the syllable in the sentence",
        ),
        bme("word_in_sentence", "B | M | E of the word in the sentence"),
        bme(
            "phrase_in_sentence",
            "B | M | E of the phrase in the sentence",
        ),
        col(
            "questions",
            list_bool,
            false,
            "",
            "The current phone's answers to the 57 questions of data/phone_questions.toml, in file order (false for silences)",
        ),
        col(
            "embedding",
            list_f32,
            false,
            "",
            "The word's embedding (word_embeddings.vector, 96 values, unitless); zeros in silence and where the word has none",
        ),
    ],
};

pub const EMBEDDING_STATS: TableDef = TableDef {
    name: "embedding_stats",
    version: 1,
    status: TableStatus::Stable,
    stage: "embedding_stats",
    grain: "one row per embedding dimension",
    sharding: "one shard for the corpus (all.parquet)",
    doc: "Normalisation statistics of the word embeddings over the words of the training split \
          (each transcript word once)",
    columns: &[
        col("feature", utf8, false, "", "Always embedding"),
        col("dim", i32_, false, "", "Dimension, 0-based"),
        col("mean", f64_, false, "", "Mean over train words"),
        col(
            "std",
            f64_,
            false,
            "",
            "Population standard deviation over train words",
        ),
        col(
            "frames",
            i64_,
            false,
            "words",
            "Train words the statistics are computed over",
        ),
    ],
};

pub const WORD_EMBEDDINGS: TableDef = TableDef {
    name: "word_embeddings",
    version: 1,
    status: TableStatus::Draft,
    stage: "word_embeddings",
    grain: "one row per (sentence, word)",
    sharding: "one shard per recording",
    doc: "A 96-D vector per transcript word (paper 2.2.1). Each sentence is embedded as one text, its \
          words joined by single spaces; with the default provider (spacy) the vector is the mean of \
          spaCy en_core_web_sm's tok2vec rows (doc.tensor) over the word's tokens, tokens without a \
          letter or digit left out unless the word has only such tokens. The file metadata \
          `gesture.embedding_provider` names the provider (spacy | static | none)",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        col(
            "word_index",
            i32_,
            false,
            "",
            "Position of the word in sentences.words, 0-based",
        ),
        col(
            "word",
            utf8,
            false,
            "",
            "The word as written (sentences.words.word)",
        ),
        col(
            "tokens",
            list_utf8,
            false,
            "",
            "The provider's tokens of the word: spaCy's tokens (e.g. do, n't), the looked-up key for static, none for none",
        ),
        col(
            "known",
            bool_,
            false,
            "",
            "False when the provider had no vector for the word (a static vectors file without it); the vector is then zeros",
        ),
        col(
            "vector",
            list_f32,
            false,
            "",
            "The word's embedding: 96 values (unitless activations)",
        ),
    ],
};
