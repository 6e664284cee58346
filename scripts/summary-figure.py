#!/usr/bin/env python3
"""Print figures of a one-run `srp` summary.json (the run's own keys, then the document's).

Usage: summary-figure.py SUMMARY KEY...   one value per line; exit 1 naming a missing key.
       summary-figure.py SUMMARY --show   every scalar figure as "key = value".
"""
import json
import sys

doc = json.load(open(sys.argv[1]))
run = (doc.get("runs") or [{}])[0]
merged = {**doc, **run}
if sys.argv[2:] == ["--show"]:
    for k, v in merged.items():
        if isinstance(v, (int, float, str, bool)) or v is None:
            print(f"{k} = {json.dumps(v)}")
    sys.exit(0)
for key in sys.argv[2:]:
    if key not in merged:
        sys.exit(f"{sys.argv[1]}: no {key}")
    v = merged[key]
    print(json.dumps(v) if not isinstance(v, str) else v)
