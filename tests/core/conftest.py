"""Core unit tests: plain Python, no QGIS. Makes the local fixture modules importable."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))
