"""spaCy's own tok2vec output for a list of texts: the reference our Rust
reimplementation (stages/embed/src) is checked against.

Reads a JSON list of texts on stdin; writes, for each text, the tokens
(text, character offset idx, trailing whitespace, NORM) and doc.tensor
(token x 96) as JSON on stdout. The model folder is argv[1].
"""

import json
import sys

import spacy

model = sys.argv[1]
texts = json.load(sys.stdin)
nlp = spacy.load(model, exclude=["tagger", "parser", "senter", "attribute_ruler", "lemmatizer", "ner"])
out = []
for doc in nlp.pipe(texts):
    out.append(
        {
            "tokens": [
                {"text": t.text, "idx": t.idx, "ws": t.whitespace_ != "", "norm": t.norm_,
                 "shape": t.shape_, "prefix": t.prefix_, "suffix": t.suffix_}
                for t in doc
            ],
            "tensor": doc.tensor.tolist(),
        }
    )
json.dump(out, sys.stdout)
