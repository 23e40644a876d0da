"""One workflow per Processing algorithm (issue 10): the single function that an
algorithm, and later a dock, calls. Each loads and checks its inputs
(:mod:`.inputs`: reader errors stop the run), checks its outputs (no writing into the
input mission, :mod:`..io.output_guard`), runs the core functions, writes its results
atomically (:func:`..io.atomic.atomic_folder` for results folders) and returns a
JSON-able summary.

| module | algorithm |
|---|---|
| :mod:`.validate` | ``threeline:validatemission`` |
| :mod:`.simulate` | ``threeline:simulatemission`` |
| :mod:`.mechanize` | ``threeline:mechanize`` |
| :mod:`.tiepoints` | ``threeline:tiepoints`` |
| :mod:`.aerotriangulate` | ``threeline:aerotriangulate`` |
"""
