# Malformed trial file for tests/unit/test_bad_config_corpus.cpp: nothing but comments.
# The file holds nothing but these comments; the loader must refuse it as declared below.
# Line: none: an empty file has no line to name.
# expect: key=none line=none message="the file is empty"
