"""Writes a table folder the renderer accepts from an array of cell values (the scripts' spliced tables).

The folder holds table.npy, the stderr copied from the table it was spliced from, and that table's table.json with the
new table.npy's hash (msnet-render refuses a table.npy whose content does not match the hash its table.json records).
Imported by band-attribution.py and level-attribution.py."""
import hashlib
import json
import os
import shutil

import numpy as np


def write_table(folder, values, like):
    """Write `values` (shape 3 x rho x z x theta x phi) into `folder` as a table with the metadata of table folder
    `like` (its table.json, its table_stderr.npy)."""
    os.makedirs(folder, exist_ok=True)
    path = os.path.join(folder, 'table.npy')
    np.save(path, values)
    if os.path.abspath(like) != os.path.abspath(folder):
        shutil.copy(os.path.join(like, 'table_stderr.npy'), folder)
    meta = json.load(open(os.path.join(like, 'table.json')))
    meta['inputs']['table.npy']['hash'] = hashlib.sha256(open(path, 'rb').read()).hexdigest()
    json.dump(meta, open(os.path.join(folder, 'table.json'), 'w'), indent=1)
