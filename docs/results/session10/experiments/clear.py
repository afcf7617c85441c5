import importlib, os
O = importlib.import_module("warptex.optimize")
O.RECENTRE_CLEAR_SIMILARITY = float(os.environ["CLEAR"])
