"""Contact models: how the objects push on each other through the external edges.

A contact model decides three things, and only these (the rest of a round is the same for all):

* which external edges exist for the current correspondences, and their output function
  (the object engine's view: one edge object per directed pair);
* the force the external edges put on every node, on whole arrays (the vectorised engine's view);
* the correction step after collision detection (section 2.9's "add half the depth", or its
  replacement).

Built in: :class:`~dynnet.contact.transmitted.TransmittedContact` (the paper, section 2.11) and
:class:`~dynnet.contact.force.ForceContact` (contact forces carried as node state, the converging
mode). A new model is one new module with the same methods, registered in :data:`CONTACT_MODELS`.

The force contact's rows beyond the detector's one per vertex, each rule one module, all
assembled by :func:`dynnet.contact.force.contact_rows` for the rounds and the direct solver alike:
:mod:`~dynnet.contact.creases` (a vertex in a concave crease, and rows kept while their force is
released), :mod:`~dynnet.contact.edges` (edge-edge rows: no edge through an edge); and
:mod:`~dynnet.contact.normals`, the direct solver's held contact normals.
"""

from dynnet.contact.force import ForceContact
from dynnet.contact.transmitted import TransmittedContact

CONTACT_MODELS = {"transmitted": TransmittedContact, "force": ForceContact}

__all__ = ["CONTACT_MODELS", "ForceContact", "TransmittedContact"]
