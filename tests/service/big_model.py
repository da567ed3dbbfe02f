#!/usr/bin/env python3
"""Writes the 220-state dense test model of the service scripts (a sweep of
40 points on it runs for seconds): big_model.py OUT.json"""
import json
import random
import sys

random.seed(4)
n = 220
A = [[(-1.0 - i * 0.05 if i == j else random.gauss(0, 0.01)) for j in range(n)] for i in range(n)]
B = [[random.gauss(0, 1)] for _ in range(n)]
C = [[random.gauss(0, 1) for _ in range(n)]]
json.dump({"format": "ase-model/1", "name": "big", "state_space": {"A": A, "B": B, "C": C}}, open(sys.argv[1], "w"))
