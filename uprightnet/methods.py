"""The names of the estimation methods (:mod:`uprightnet.inference` describes them).

Apart from :mod:`uprightnet.inference` so that the command line can offer them without loading
torch: ``network`` (the network alone), ``lines`` (line segments alone), ``hybrid`` (both).
"""

from typing import Literal, get_args

Method = Literal["network", "lines", "hybrid"]
METHODS: tuple[str, ...] = get_args(Method)
