"""The model spec: what makes a model (its conventions, its morphology and any prescribed angles) as one object.

A :class:`ModelSpec` is what every study, worker and cache receives instead of a built
model: it is small, frozen, hashable and picklable, it serializes to JSON data and back
(:meth:`ModelSpec.to_dict`, :meth:`ModelSpec.from_dict`), it names itself with a stable
SHA-256 (:meth:`ModelSpec.digest`), and :meth:`ModelSpec.build` gives the model
(``build_model`` is deterministic, so every process that builds a spec integrates the same
equations).
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, fields, replace

from . import insects
from .conventions import Conventions
from .model import Model, build_model
from .morphology import Morphology
from .prescribed import Prescription


def _morphology_dict(morph: Morphology) -> dict:
    """The fields of ``morph`` that take part in its equality (its ``source`` text does not)."""
    return {f.name: getattr(morph, f.name) for f in fields(morph) if f.compare}


@dataclass(frozen=True)
class ModelSpec:
    """The conventions and morphology of one model, and the angles it prescribes.

    Attributes
    ----------
    conventions : Conventions
        Every open modelling choice (default ``Conventions()``, the paper-implied reading).
    morphology : Morphology
        Wing and body (default ``Morphology.fruit_fly()``, Table I).
    prescription : dynamics.prescribed.Prescription or None
        Angles given as functions of time (``build_model(prescribed=...)``), e.g. the deviation
        held at zero (``Prescription.held("theta")``); None (default): every angle passive. A
        spec without one serializes and hashes as it did before the field existed.
    """

    conventions: Conventions = field(default_factory=Conventions)
    morphology: Morphology = field(default_factory=Morphology.fruit_fly)
    prescription: Prescription | None = None

    def __post_init__(self):
        if not isinstance(self.conventions, Conventions):
            raise TypeError(f"ModelSpec.conventions must be a dynamics.Conventions, "
                            f"got {type(self.conventions).__name__}")
        if not isinstance(self.morphology, Morphology):
            raise TypeError(f"ModelSpec.morphology must be a dynamics.Morphology, "
                            f"got {type(self.morphology).__name__}")
        if self.prescription is not None and not isinstance(self.prescription, Prescription):
            raise TypeError(f"ModelSpec.prescription must be a dynamics.prescribed.Prescription or None, "
                            f"got {type(self.prescription).__name__}")

    @classmethod
    def default(cls) -> "ModelSpec":
        """``Conventions()`` and the fruit fly: the spec of ``build_model()``."""
        return cls()

    @classmethod
    def of(cls, model: Model) -> "ModelSpec":
        """The spec of a built model (``ModelSpec.of(spec.build()) == spec``).

        Raises ValueError for a model built with symbolic morphology fields (it is not the
        model of any spec).
        """
        if getattr(model, "symbolic", ()):
            raise ValueError(f"a model with symbolic morphology fields {tuple(model.symbolic)} has no ModelSpec; "
                             "build it with build_model(conventions, morphology) instead")
        return cls(model.conventions, model.morphology, model.prescription)

    @classmethod
    def for_insect(cls, name: str, conventions: Conventions | None = None) -> "ModelSpec":
        """The registered insect ``name`` (``dynamics.insects``) under ``conventions``."""
        return cls(conventions or Conventions(), insects.get(name))

    def with_(self, **changes) -> "ModelSpec":
        """A copy with ``conventions``, ``morphology`` and/or ``prescription`` replaced."""
        return replace(self, **changes)

    def build(self) -> Model:
        """``dynamics.build_model(self.conventions, self.morphology, prescribed=self.prescription)``."""
        return build_model(self.conventions, self.morphology, prescribed=self.prescription)

    @property
    def insect(self) -> str:
        """The registered insect whose morphology this is, or ``"custom"``."""
        return insects.name_of(self.morphology)

    @property
    def reading(self) -> str:
        """The named reading of the conventions (``Conventions.reading_name()``), or ``"custom"``."""
        return self.conventions.reading_name()

    def to_dict(self) -> dict:
        """JSON-ready data: ``{"conventions": {...}, "morphology": {...}, "insect": name}``.

        ``morphology`` holds the fields that take part in equality (not the ``source``
        text); ``insect`` is :attr:`insect`, a label that :meth:`from_dict` does not need;
        ``prescription`` (``Prescription.to_dict``) is there only when the spec has one.
        """
        data = {"conventions": self.conventions.as_dict(), "morphology": _morphology_dict(self.morphology),
                "insect": self.insect}
        if self.prescription is not None:
            data["prescription"] = self.prescription.to_dict()
        return json.loads(json.dumps(data))

    @classmethod
    def from_dict(cls, data: dict) -> "ModelSpec":
        """The spec of :meth:`to_dict`'s data (``from_dict(s.to_dict()) == s``).

        The numbers make the spec; ``insect`` only names a registered insect's citation
        (``Morphology.source``) when its numbers are that insect's. Unknown or missing
        fields raise ValueError naming them.
        """
        if not isinstance(data, dict) or not {"conventions", "morphology"} <= set(data):
            raise ValueError("a ModelSpec dict needs 'conventions' and 'morphology' entries "
                             f"(as ModelSpec.to_dict() writes), got {sorted(data) if isinstance(data, dict) else data!r}")
        try:
            conv = Conventions(**data["conventions"])
        except TypeError as err:
            raise ValueError(f"ModelSpec.from_dict: conventions: {err}") from None
        try:
            morph = Morphology(**{k: v for k, v in data["morphology"].items() if k != "source"})
        except TypeError as err:
            raise ValueError(f"ModelSpec.from_dict: morphology: {err}") from None
        name = data.get("insect")
        if name in insects.names() and insects.get(name) == morph:
            morph = replace(morph, source=insects.get(name).source)
        presc = data.get("prescription")
        return cls(conv, morph, None if presc is None else Prescription.from_dict(presc))

    def canonical_json(self) -> str:
        """The conventions, morphology and any prescription as JSON with sorted keys and no spaces
        (what :meth:`digest` hashes); the prescription's ``source`` text is left out, as it is of its equality."""
        data = {"conventions": self.conventions.as_dict(), "morphology": _morphology_dict(self.morphology)}
        if self.prescription is not None:
            data["prescription"] = {k: v for k, v in self.prescription.to_dict().items() if k != "source"}
        return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)

    def digest(self) -> str:
        """SHA-256 (hex) of :meth:`canonical_json`: equal specs, equal digests, in any process."""
        return hashlib.sha256(self.canonical_json().encode()).hexdigest()
