import os
import sys

# Let the tests import `tests.utils` whatever the working directory.
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
