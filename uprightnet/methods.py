"""The names of the estimation methods and of the mirror settings (:mod:`uprightnet.inference`
describes them).

Apart from :mod:`uprightnet.inference` so that the command line can offer them without loading
torch: ``network`` (the network alone), ``lines`` (line segments alone), ``hybrid`` (both); the
network also looks at the photo's mirror image ``always``, where the estimate is ``weak``, or ``never``.
"""

from typing import Literal, get_args

Method = Literal["network", "lines", "hybrid"]
METHODS: tuple[str, ...] = get_args(Method)

Mirror = Literal["always", "weak", "never"]
MIRRORS: tuple[str, ...] = get_args(Mirror)
