"""Pictures: scenarios and plans (:mod:`pushr.viz.scene`), trials and their GIFs (:mod:`pushr.viz.trial`).
Import these modules only where a picture is made: they load matplotlib."""
