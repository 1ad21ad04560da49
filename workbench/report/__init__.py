"""What a person reads of an archive: the result tables (:mod:`.tables`), the text of ``haor
run`` and ``haor show`` (:mod:`.text`), the figures (:mod:`.figures`) and the HTML report
(:mod:`.html`). It only reads archives: it never samples, evaluates or analyses."""
