# SPDX-License-Identifier: BSD-3-Clause
"""Unit tests of training/ (standard unittest, CPU, seconds):

  cd /work/main && /usr/bin/python3 -m unittest discover -s training/tests -t training -v
"""
import os
import sys

# The training modules import each other as top-level modules (training/ is their script directory).
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
