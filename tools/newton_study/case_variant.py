#!/usr/bin/env python3
"""Writes a variant of a case file: its heterogeneity seed and final axial
strain changed, its [newton] table replaced by the given lines (';' between
lines), the packing path made absolute.

usage: case_variant.py BASE OUT SEED STRAIN "key = value; key = value"
"""
import os
import re
import sys

base, out, seed, strain, lines = sys.argv[1:6]
s = open(base).read()
s = re.sub(r"\n\[newton\][^\[]*", "\n", s)
s = s.replace('packing = "cells/', 'packing = "' + os.path.dirname(os.path.abspath(base)) + "/cells/")
s = re.sub(r"(?m)^axial_strain = \S+", f"axial_strain = {strain}", s)
head, sep, tail = s.partition("[heterogeneity]")
tail = re.sub(r"(?m)^seed = \S+", f"seed = {seed}", tail, count=1)
s = head + sep + tail
s += "\n[newton]\n" + "\n".join(l.strip() for l in lines.split(";") if l.strip()) + "\n"
open(out, "w").write(s)
