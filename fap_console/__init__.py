"""fap-console: ground-test console for the Flying Android Project's interface board.

Kept light on purpose: importing the package pulls in neither serial nor textual.
"""

__version__ = "0.1.0"
