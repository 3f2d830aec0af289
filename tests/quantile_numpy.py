"""numpy's default quantiles of the numbers in a file (one per line) at the given q values,
one repr per line: the reference `quantile_numpy_agreement` checks data_schema::quantile with."""
import sys

import numpy

values = numpy.loadtxt(sys.argv[1], dtype=numpy.float64, ndmin=1)
for q in sys.argv[2:]:
    print(repr(float(numpy.quantile(values, float(q)))))
