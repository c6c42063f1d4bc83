"""The JSON documents of a text that holds several one after another, as `scmflow bench --json`
runs appended to one file or piped into one stream write them (stdlib only)."""
import json


def documents(text):
    """Each JSON document of `text`, in order (whitespace between them is skipped)."""
    dec, i = json.JSONDecoder(), 0
    while i < len(text):
        if text[i].isspace():
            i += 1
            continue
        doc, i = dec.raw_decode(text, i)
        yield doc
