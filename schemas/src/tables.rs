//! Every table of the dataset. Times are seconds from the start of the
//! recording's audio; frame indices are on the shared [`crate::FrameGrid`].

use std::sync::Arc;

use arrow::datatypes::{DataType, Field, Fields};

use crate::column::{ColumnDef, TableDef, TableStatus};

fn utf8() -> DataType {
    DataType::Utf8
}
fn i32_() -> DataType {
    DataType::Int32
}
fn i64_() -> DataType {
    DataType::Int64
}
fn f32_() -> DataType {
    DataType::Float32
}
fn f64_() -> DataType {
    DataType::Float64
}
fn bool_() -> DataType {
    DataType::Boolean
}
fn list_of(item: DataType) -> DataType {
    DataType::List(Arc::new(Field::new("item", item, true)))
}
fn fixed_f32(n: i32) -> DataType {
    DataType::FixedSizeList(Arc::new(Field::new("item", DataType::Float32, false)), n)
}
fn list_utf8() -> DataType {
    list_of(DataType::Utf8)
}
fn list_i32() -> DataType {
    list_of(DataType::Int32)
}
fn list_f32() -> DataType {
    list_of(DataType::Float32)
}
fn f32x3() -> DataType {
    fixed_f32(3)
}

/// Struct type of one transcript word in `recordings.words`.
pub(crate) fn transcript_word_type() -> DataType {
    DataType::Struct(Fields::from(vec![
        Field::new("segment", DataType::Int32, false),
        Field::new("word", DataType::Utf8, false),
        Field::new("start_s", DataType::Float64, true),
        Field::new("end_s", DataType::Float64, true),
        Field::new("time_error", DataType::Utf8, true),
    ]))
}
fn transcript_words() -> DataType {
    list_of(transcript_word_type())
}

/// Struct type of one word in `sentences.words`.
pub(crate) fn sentence_word_type() -> DataType {
    DataType::Struct(Fields::from(vec![
        Field::new("word", DataType::Utf8, false),
        Field::new("start_s", DataType::Float64, true),
        Field::new("end_s", DataType::Float64, true),
    ]))
}
fn sentence_words() -> DataType {
    list_of(sentence_word_type())
}

const fn col(
    name: &'static str,
    data_type: fn() -> DataType,
    nullable: bool,
    unit: &'static str,
    doc: &'static str,
) -> ColumnDef {
    ColumnDef {
        name,
        data_type,
        nullable,
        unit,
        doc,
    }
}

const RECORDING_ID: ColumnDef = col(
    "recording_id",
    utf8,
    false,
    "",
    "Recording name: the audio file's stem, e.g. Recording_001 or TestSeq001",
);
const SENTENCE_ID: ColumnDef = col(
    "sentence_id",
    utf8,
    false,
    "",
    "Sentence key: <recording_id>_s<index, 4 digits>, e.g. Recording_001_s0007",
);
const FRAME: ColumnDef = col(
    "frame",
    i32_,
    false,
    "frames @ fps",
    "Frame index within the sentence, 0-based; recording frame = sentences.frame_start + frame",
);
const FRAME_TIME: ColumnDef = col(
    "time_s",
    f64_,
    false,
    "s",
    "Time of the frame from the start of the recording: (frame_start + frame) / fps",
);

pub const RECORDINGS: TableDef = TableDef {
    name: "recordings",
    version: 1,
    status: TableStatus::Stable,
    stage: "ingest",
    grain: "one row per recording",
    sharding: "one shard per recording",
    doc: "What the corpus holds: each recording's audio, motion and transcript files, their \
          headers, content hashes, split, and the transcript's words",
    columns: &[
        RECORDING_ID,
        col(
            "subset",
            utf8,
            true,
            "",
            "Folder of the GENEA release the recording came from (Training_data, Test_data); null in other layouts",
        ),
        col(
            "split",
            utf8,
            false,
            "",
            "train | dev | test, from the ingest.split rules",
        ),
        col(
            "audio_file",
            utf8,
            false,
            "",
            "Audio path relative to the corpus folder",
        ),
        col(
            "audio_blake3",
            utf8,
            false,
            "",
            "blake3 of the audio file's bytes, hex",
        ),
        col(
            "audio_bytes",
            i64_,
            false,
            "bytes",
            "Size of the audio file",
        ),
        col("sample_rate", i32_, false, "Hz", "Audio sample rate"),
        col("channels", i32_, false, "", "Audio channel count"),
        col(
            "sample_format",
            utf8,
            false,
            "",
            "int | float: WAV sample encoding",
        ),
        col(
            "bits_per_sample",
            i32_,
            false,
            "bits",
            "Bits per sample of one channel",
        ),
        col(
            "audio_samples",
            i64_,
            false,
            "samples",
            "Samples per channel actually present in the file",
        ),
        col(
            "audio_duration_s",
            f64_,
            false,
            "s",
            "audio_samples / sample_rate",
        ),
        col(
            "motion_file",
            utf8,
            true,
            "",
            "BVH path relative to the corpus folder; null when the recording has no motion",
        ),
        col(
            "motion_blake3",
            utf8,
            true,
            "",
            "blake3 of the BVH file's bytes, hex",
        ),
        col(
            "motion_fps",
            f64_,
            true,
            "Hz",
            "Motion frame rate: 1 / Frame Time",
        ),
        col(
            "motion_frames",
            i64_,
            true,
            "frames @ motion_fps",
            "Frames in the BVH MOTION section",
        ),
        col(
            "motion_joints",
            i32_,
            true,
            "",
            "Joints in the BVH hierarchy (End Sites not counted)",
        ),
        col(
            "motion_channels",
            i32_,
            true,
            "",
            "Channel values per BVH frame",
        ),
        col(
            "motion_duration_s",
            f64_,
            true,
            "s",
            "motion_frames / motion_fps",
        ),
        col(
            "duration_mismatch_s",
            f64_,
            true,
            "s",
            "motion_duration_s - audio_duration_s; beyond ingest.duration_tolerance_s it is reported as a warning",
        ),
        col(
            "transcript_file",
            utf8,
            true,
            "",
            "Transcript path relative to the corpus folder; null when there is none",
        ),
        col(
            "transcript_blake3",
            utf8,
            true,
            "",
            "blake3 of the transcript file's bytes, hex",
        ),
        col(
            "transcript_format",
            utf8,
            true,
            "",
            "google_stt_json | pocketsphinx_json | gentle_json | tsv | textgrid | text",
        ),
        col(
            "transcript_segments",
            i32_,
            true,
            "",
            "Segments in the transcript (Google STT results / alternatives blocks; 1 for other forms)",
        ),
        col(
            "words",
            transcript_words,
            true,
            "",
            "Transcript words in order: {segment, word (as written, punctuation kept), start_s, end_s (s, null when the form has no times), time_error (why the times are unusable, naming file and field; null when fine)}",
        ),
    ],
};

pub const SENTENCES: TableDef = TableDef {
    name: "sentences",
    version: 1,
    status: TableStatus::Stable,
    stage: "segment",
    grain: "one row per sentence",
    sharding: "one shard per recording",
    doc: "Transcripts cut into sentences: at segment boundaries, then at sentence-final \
          punctuation (paper section 2.1.1)",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        col(
            "index",
            i32_,
            false,
            "",
            "Position of the sentence in its recording, 0-based",
        ),
        col(
            "split",
            utf8,
            false,
            "",
            "train | dev | test, from the recording",
        ),
        col(
            "segment",
            i32_,
            false,
            "",
            "Transcript segment the sentence came from, 0-based",
        ),
        col(
            "start_s",
            f64_,
            true,
            "s",
            "Start of the first word; null when the transcript has no times",
        ),
        col(
            "end_s",
            f64_,
            true,
            "s",
            "End of the last word; null when the transcript has no times",
        ),
        col("duration_s", f64_, true, "s", "end_s - start_s"),
        col(
            "fps",
            f64_,
            false,
            "Hz",
            "Frame rate of the frame grid below (segment.fps)",
        ),
        col(
            "frame_start",
            i64_,
            true,
            "frames @ fps",
            "First recording frame of the sentence: ceil(start_s * fps)",
        ),
        col(
            "frame_count",
            i32_,
            true,
            "frames @ fps",
            "Frames of the sentence: ceil(end_s * fps) - frame_start; every per-frame table of the sentence has this many rows",
        ),
        col(
            "text",
            utf8,
            false,
            "",
            "The sentence's words joined by single spaces, punctuation kept",
        ),
        col("word_count", i32_, false, "", "Number of words"),
        col(
            "words",
            sentence_words,
            false,
            "",
            "Words in order: {word (as written), start_s, end_s (s, null when untimed)}",
        ),
    ],
};

pub const FAILURES: TableDef = TableDef {
    name: "failures",
    version: 1,
    status: TableStatus::Stable,
    stage: "(every stage)",
    grain: "one row per failed shard, dropped item or warning",
    sharding: "one file per stage: <build>/<stage>/_failures/failures.parquet",
    doc: "What went wrong in a stage, by recording; rebuilt at the end of every run of the stage",
    columns: &[
        col("stage", utf8, false, "", "Stage that reported it"),
        col("shard", utf8, false, "", "Shard (recording id) it concerns"),
        col(
            "item",
            utf8,
            true,
            "",
            "Item inside the shard (e.g. sentence id); null when the whole shard is concerned",
        ),
        col(
            "severity",
            utf8,
            false,
            "",
            "error: the shard produced no output | dropped: one item was left out | warning: output kept",
        ),
        col(
            "file",
            utf8,
            true,
            "",
            "Input file concerned, relative to the corpus folder",
        ),
        col(
            "location",
            utf8,
            true,
            "",
            "Where in the file: line[:column] or a field path such as [0].alternatives[0].words[3].start_time",
        ),
        col(
            "message",
            utf8,
            false,
            "",
            "What went wrong, naming file and location",
        ),
    ],
};

pub const LEXICON: TableDef = TableDef {
    name: "lexicon",
    version: 1,
    status: TableStatus::Stable,
    stage: "lexicon",
    grain: "one row per (word, pronunciation)",
    sharding: "one shard for the corpus (all)",
    doc: "Pronunciation of every normalised word of the corpus's sentences, in the paper's \
          41-symbol phone set (39 stress-free ARPAbet phones + sil + sp)",
    columns: &[
        col(
            "word",
            utf8,
            false,
            "",
            "Normalised word: lower case, outer punctuation stripped, numbers spelt out (rule in stages/src/lexicon)",
        ),
        col(
            "variant",
            i32_,
            false,
            "",
            "Pronunciation index, 0-based, in the source's order (CMUdict's base entry first)",
        ),
        col(
            "phones",
            list_utf8,
            false,
            "",
            "Stress-free ARPAbet phones, e.g. [R, EH, D]",
        ),
        col(
            "stress",
            list_i32,
            false,
            "",
            "Lexical stress per phone: 0, 1, 2 for vowels; -1 for consonants",
        ),
        col(
            "source",
            utf8,
            false,
            "",
            "user (lexicon.user_lexicon) | cmudict (CMU Pronouncing Dictionary 0.7b) | builtin (fillers) | g2p (letter-to-sound)",
        ),
    ],
};

pub const ALIGNMENTS: TableDef = TableDef {
    name: "alignments",
    version: 2,
    status: TableStatus::Stable,
    stage: "align",
    grain: "one row per aligned word or phone, silences included",
    sharding: "one shard per recording",
    doc: "Word and phone time stamps of every aligned sentence (paper 2.1.2), on a 10 ms grid; \
          each sentence's tiers tile its aligned window, silences explicit as sil / sp rows",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        col("tier", utf8, false, "", "word | phone"),
        col(
            "index",
            i32_,
            false,
            "",
            "Position in the sentence's tier, 0-based",
        ),
        col(
            "label",
            utf8,
            false,
            "",
            "Normalised word or stress-free phone; silences in both tiers: sil (leading/trailing silence, or a long pause between words) and sp (a short pause); spn in the word tier: untranscribed speech between words (a filler, a repetition, a word the transcript leaves out), over one sp phone row",
        ),
        col(
            "start_s",
            f64_,
            false,
            "s",
            "Start time, from the start of the recording",
        ),
        col(
            "end_s",
            f64_,
            false,
            "s",
            "End time; equals the next row's start_s within a tier",
        ),
        col(
            "word_index",
            i32_,
            true,
            "",
            "Phones: index (in the word tier) of the word they belong to; null for silences and words",
        ),
        col(
            "token",
            i32_,
            true,
            "",
            "Words: index in sentences.words of the transcript word it came from (\"45\" gives forty + five); null for silences and phones",
        ),
        col(
            "stress",
            i32_,
            true,
            "",
            "Vowels: lexical stress 0, 1, 2 of the pronunciation chosen; null otherwise",
        ),
    ],
};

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

pub const MOTION: TableDef = TableDef {
    name: "motion",
    version: 1,
    status: TableStatus::Stable,
    stage: "motion",
    grain: "one row per (sentence, frame)",
    sharding: "one shard per recording",
    doc: "Exponential maps of the selected joints (paper 2.3), slerp-resampled from the BVH to \
          the frame grid; the Parquet metadata gesture.joints lists the joints in order",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        FRAME,
        FRAME_TIME,
        col(
            "expmap",
            list_f32,
            false,
            "rad",
            "Local rotation of each selected joint as axis * angle (x, y, z), joint-major in motion.joints order: 45 values for the paper's 15 joints; continuous over the recording (no 2 pi jumps)",
        ),
        col(
            "root_position",
            f32x3,
            false,
            "cm",
            "Root joint translation (OFFSET + position channels), kept for completeness: the features are hip-centric",
        ),
        col(
            "root_rotation",
            f32x3,
            false,
            "rad",
            "Root joint rotation as an exponential map, kept for completeness",
        ),
    ],
};

pub const MOTION_STATS: TableDef = TableDef {
    name: "motion_stats",
    version: 1,
    status: TableStatus::Stable,
    stage: "motion_stats",
    grain: "one row per expmap dimension",
    sharding: "one shard for the corpus (all.parquet)",
    doc: "Normalisation statistics of motion.expmap over the frames of the training split",
    columns: &[
        col(
            "dim",
            i32_,
            false,
            "",
            "Dimension of motion.expmap, 0-based",
        ),
        col("joint", utf8, false, "", "Joint the dimension belongs to"),
        col(
            "axis",
            utf8,
            false,
            "",
            "x | y | z component of the exponential map",
        ),
        col("mean", f64_, false, "rad", "Mean over train frames"),
        col(
            "std",
            f64_,
            false,
            "rad",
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

pub const DAE_CODES: TableDef = TableDef {
    name: "dae_codes",
    version: 3,
    status: TableStatus::Draft,
    stage: "dae_codes",
    grain: "one row per (sentence, frame)",
    sharding: "one shard per recording",
    doc: "Bottleneck codes of the denoising autoencoder (40-D in the paper): the model's motion target. \
          The width is a param, recorded in the file metadata `gesture.code_width`",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        FRAME,
        FRAME_TIME,
        col(
            "code",
            list_f32,
            false,
            "",
            "DAE bottleneck activation (tanh, in [-1, 1]); `gesture.code_width` values",
        ),
        col(
            "recon_error",
            f32_,
            false,
            "rad",
            "Geodesic angle between the frame's rotations and their reconstruction (encode then decode), mean over joints",
        ),
    ],
};

pub const PREDICTIONS: TableDef = TableDef {
    name: "predictions",
    version: 3,
    status: TableStatus::Draft,
    stage: "predict",
    grain: "one row per (model, sentence, frame)",
    sharding: "one shard per recording",
    doc: "The gesture models' predictions for every frame of every aligned sentence (all \
          splits, and recordings without motion): the DAE code and its decoded, smoothed \
          exponential maps. Widths follow the params: `gesture.code_width` and \
          `gesture.joints` in the file metadata",
    columns: &[
        RECORDING_ID,
        col(
            "model",
            utf8,
            false,
            "",
            "Which model: model (all inputs) or an ablation, model_audio_only | model_text_only | model_no_embedding",
        ),
        SENTENCE_ID,
        FRAME,
        FRAME_TIME,
        col(
            "code",
            list_f32,
            false,
            "",
            "Predicted DAE code; `gesture.code_width` values",
        ),
        col(
            "expmap",
            list_f32,
            false,
            "rad",
            "Decoded exponential maps, Savitzky-Golay smoothed along the sentence (`[smoothing]`): (x, y, z) per joint of `gesture.joints`",
        ),
    ],
};

pub const TRAINING_LOG: TableDef = TableDef {
    name: "training_log",
    version: 2,
    status: TableStatus::Draft,
    stage: "train",
    grain: "one row per (model, phase, epoch)",
    sharding: "one shard per model",
    doc: "Loss curves of every training run. No wall-clock times: the log is promised \
          byte-identical; wall time goes to the console and the stage's `_timings.json`",
    columns: &[
        col("model", utf8, false, "", "dae | blstm"),
        col(
            "phase",
            utf8,
            false,
            "",
            "dae: pretrain1 (outer layers) | pretrain2 (inner layers) | finetune; blstm: train",
        ),
        col("epoch", i32_, false, "", "Epoch, 1-based"),
        col("train_loss", f64_, false, "MSE", "Mean training loss"),
        col("val_loss", f64_, true, "MSE", "Validation loss"),
        col("learning_rate", f64_, false, "", "Learning rate"),
        col(
            "best",
            bool_,
            false,
            "",
            "Whether the model was saved at this epoch",
        ),
    ],
};

pub const METRICS: TableDef = TableDef {
    name: "metrics",
    version: 2,
    status: TableStatus::Draft,
    stage: "evaluate",
    grain: "one row per (system, sequence, metric), plus one per (system, metric) over all sequences",
    sharding: "one shard for the corpus",
    doc: "Objective measures of generated motion against natural motion (the GENEA 2020 \
          numerical evaluation): average jerk and acceleration, Hellinger distance of speed \
          histograms, canonical correlation",
    columns: &[
        col(
            "system",
            utf8,
            false,
            "",
            "What was scored: natural, a system's name, mean_pose, mismatched, ...",
        ),
        col(
            "split",
            utf8,
            true,
            "",
            "dev | test in the pipeline; null for folders scored by `gesture evaluate`",
        ),
        col(
            "sequence",
            utf8,
            true,
            "",
            "Sequence (BVH file stem or recording id); null for a value over all sequences",
        ),
        col(
            "metric",
            utf8,
            false,
            "",
            "aj | aa (mean over joints) | hellinger_speed (wrists) | cca",
        ),
        col("value", f64_, false, "(see unit)", "Value"),
        col(
            "unit",
            utf8,
            false,
            "",
            "Unit of value: cm/s^3, cm/s^2, or empty for unitless measures",
        ),
    ],
};

/// Every table, in pipeline order.
pub fn all_tables() -> &'static [TableDef] {
    &[
        RECORDINGS,
        SENTENCES,
        LEXICON,
        ALIGNMENTS,
        WORD_EMBEDDINGS,
        EMBEDDING_STATS,
        AUDIO_FEATURES,
        AUDIO_STATS,
        TEXT_FEATURES,
        MOTION,
        MOTION_STATS,
        DAE_CODES,
        PREDICTIONS,
        TRAINING_LOG,
        METRICS,
        FAILURES,
    ]
}

/// A table by name.
pub fn table(name: &str) -> Option<&'static TableDef> {
    all_tables().iter().find(|t| t.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_builds_a_schema_with_documented_unique_columns() {
        for t in all_tables() {
            let schema = t.schema();
            assert_eq!(schema.fields().len(), t.columns.len(), "{}", t.name);
            let mut names: Vec<_> = t.columns.iter().map(|c| c.name).collect();
            names.sort();
            names.dedup();
            assert_eq!(
                names.len(),
                t.columns.len(),
                "duplicate column in {}",
                t.name
            );
            for c in t.columns {
                assert!(!c.doc.is_empty(), "{}.{} has no doc", t.name, c.name);
            }
        }
    }

    #[test]
    fn frame_tables_have_an_explicit_frame_index_and_time() {
        for t in all_tables().iter().filter(|t| t.grain.contains("frame)")) {
            assert!(t.column_index("frame").is_some(), "{}", t.name);
            assert!(t.column_index("time_s").is_some(), "{}", t.name);
        }
    }

    #[test]
    fn tables_are_found_by_name() {
        assert_eq!(table("sentences").unwrap().stage, "segment");
        assert!(table("nope").is_none());
    }
}
