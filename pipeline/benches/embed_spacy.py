"""spaCy's own speed on the same texts: nlp.pipe with only tok2vec enabled.

argv: model folder, texts file (one per line), n_process. Prints one JSON line.
"""

import json
import sys
import time

import spacy

model, path, n_process = sys.argv[1], sys.argv[2], int(sys.argv[3])
texts = [l.rstrip("\n") for l in open(path, encoding="utf-8") if l.strip()]
nlp = spacy.load(model)
nlp.select_pipes(enable=["tok2vec"])
list(nlp.pipe(texts[:50]))  # warm-up
t0 = time.perf_counter()
tokens = sum(len(d) for d in nlp.pipe(texts, batch_size=256, n_process=n_process))
secs = time.perf_counter() - t0
print(json.dumps({"system": f"spaCy {spacy.__version__} nlp.pipe, n_process={n_process}",
                  "tokens": tokens, "seconds": secs, "tokens_per_s": tokens / secs}))
