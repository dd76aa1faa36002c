#!/usr/bin/env python3
"""Write a copy of a scene at SIZE x SIZE pixels, with its mesh file's path made absolute so that the copy renders
from anywhere (the measurement scripts' first step).

Usage: docs/measurements/scene-at-size.py SCENE OUT SIZE
"""
import json
import os
import sys

source, out, size = sys.argv[1], sys.argv[2], int(sys.argv[3])
s = json.load(open(source))
s["camera"]["width"] = s["camera"]["height"] = size
b = s["medium"]["boundary"]
if "file" in b:
    b["file"] = os.path.join(os.path.dirname(os.path.abspath(source)), b["file"])
json.dump(s, open(out, "w"))
