"""The certificate: an independent judge of every run's final state (issue 10).

:func:`certify` checks a final state with code of its own (:mod:`dynnet.certificate.geometry` for
the exact inside and segment-triangle tests, its own force recomputation) and returns a
:class:`Certificate`: one :class:`CertificateItem` per check, each with pass/fail, the value, the
limit and where the worst case is. :func:`dynnet.run` reports ``converged`` only when its
certificate passes.
"""

from dynnet.certificate.certificate import ITEMS, Certificate, CertificateItem, certify

__all__ = ["ITEMS", "Certificate", "CertificateItem", "certify"]
