//! Linguistic features (paper 2.2.1, Table 1): the acoustic-class questions
//! ([`questions`], data in `data/phone_questions.toml`), syllables by the
//! maximal onset principle ([`syllables`]), one sentence's features per
//! frame ([`features`]), the model's input vector's named dimensions
//! ([`layout`]) and its values ([`vector`]). Builds on `lexicon` (the phone set) and `align` (the tiers);
//! the `text_features` table is in `tables::text_features`.

pub mod features;
pub mod layout;
pub mod questions;
pub mod syllables;
pub mod vector;
