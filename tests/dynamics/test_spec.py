"""dynamics.ModelSpec: one hashable, serializable object for conventions and morphology."""
import json
import pickle
import subprocess
import sys

import numpy as np
import pytest

from dynamics import Conventions, ModelSpec, Morphology, build_model, insects

LITERAL = Conventions.reading("literal")


def test_default_is_the_default_model():
    spec = ModelSpec.default()
    assert spec == ModelSpec() == ModelSpec(Conventions(), Morphology.fruit_fly())
    assert spec.insect == "fruit_fly" and spec.reading == "paper-implied"
    model, ref = spec.build(), build_model()
    assert (model.conventions, model.morphology) == (ref.conventions, ref.morphology)
    x, p = np.array([0.3, 0.1, -0.4, 2.0, -1.0, 3.0]), np.array([33.92, 8.0, 1410.0, 21.0])
    np.testing.assert_array_equal(np.asarray(model.rhs(x, 0.3, p)), np.asarray(ref.rhs(x, 0.3, p)))


def test_of_a_model_gives_back_its_spec():
    spec = ModelSpec(LITERAL, Morphology.fruit_fly().with_(f=200.0))
    assert ModelSpec.of(spec.build()) == spec


def test_hashable_and_equal_by_value():
    a = ModelSpec(LITERAL)
    b = ModelSpec(Conventions.reading("literal"), Morphology.fruit_fly())
    assert a == b and hash(a) == hash(b) and len({a, b, ModelSpec()}) == 2
    # the source text of a morphology is not part of the model
    c = ModelSpec(LITERAL, Morphology.fruit_fly().with_(source="another citation"))
    assert c == a and c.digest() == a.digest()


@pytest.mark.parametrize("spec", [ModelSpec(), ModelSpec(LITERAL), ModelSpec(Conventions(chord_side=1, smoothing=0.0)),
                                  ModelSpec(morphology=Morphology.fruit_fly().with_(R=2.5e-3, x0_hat=0.1)),
                                  ModelSpec(Conventions(rotational_coefficient=0.775, added_mass="flat_plate_no_munk"),
                                            Morphology.fruit_fly().with_(r0=3e-4, planform="beta_check"))])
def test_dict_round_trip_through_json(spec):
    data = json.loads(json.dumps(spec.to_dict()))
    again = ModelSpec.from_dict(data)
    assert again == spec and again.digest() == spec.digest()
    assert data["insect"] == spec.insect
    assert pickle.loads(pickle.dumps(spec)) == spec


def test_from_dict_keeps_a_registered_insects_citation():
    spec = ModelSpec.for_insect("fruit_fly")
    assert ModelSpec.from_dict(spec.to_dict()).morphology.source == insects.get("fruit_fly").source


def test_digest_names_the_numbers():
    base = ModelSpec()
    assert len(base.digest()) == 64 and base.digest() == ModelSpec().digest()
    others = [ModelSpec(LITERAL), ModelSpec(morphology=Morphology.fruit_fly().with_(m_body=2.1e-6)),
              ModelSpec(Conventions(n_blade_elements=201))]
    assert len({base.digest(), *(s.digest() for s in others)}) == 4


def test_digest_is_the_same_in_another_process():
    # no dependence on hash seeds or object identity: a worker computes the same name
    code = "from dynamics import ModelSpec, Conventions; print(ModelSpec(Conventions.reading('literal')).digest())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONHASHSEED": "123", **__import__("os").environ}).stdout.strip()
    assert out == ModelSpec(LITERAL).digest()


def test_unregistered_morphology_is_custom():
    assert ModelSpec(morphology=Morphology.fruit_fly().with_(f=100.0)).insect == "custom"


@pytest.mark.parametrize("data, words", [
    ({"conventions": {}}, "needs 'conventions' and 'morphology'"),
    ({"conventions": {"no_such": 1}, "morphology": {}}, "conventions"),
    ({"conventions": {}, "morphology": {"R": 1.0}}, "morphology"),
    ("not a dict", "needs"),
])
def test_from_dict_refuses_what_is_not_a_spec(data, words):
    with pytest.raises(ValueError, match=words):
        ModelSpec.from_dict(data)


def test_refuses_other_types():
    with pytest.raises(TypeError, match="Conventions"):
        ModelSpec("paper-implied")
    with pytest.raises(TypeError, match="Morphology"):
        ModelSpec(Conventions(), {"R": 3e-3})


def test_the_pitch_axis_choices_are_part_of_the_record_and_the_digest():
    """The root offset, the planform and the rotational coefficient are fields like any other: in
    ``to_dict`` (so a sweep or fingerprint of another wing is not resumed) and in the digest."""
    data = ModelSpec().to_dict()
    assert data["conventions"]["rotational_coefficient"] == 0.775  # the default, Ke et al. 2021's constant
    assert (data["morphology"]["r0"], data["morphology"]["planform"]) == (0.0, "beta")
    specs = [ModelSpec(Conventions(rotational_coefficient=2.0)),
             ModelSpec(Conventions(rotational_coefficient="thin_airfoil")),  # the paper's, by name
             ModelSpec(morphology=Morphology.fruit_fly().with_(r0=1e-4)),
             ModelSpec(morphology=Morphology.fruit_fly().with_(planform="beta_check")),
             ModelSpec(Conventions(added_mass="flat_plate_no_munk"))]
    assert len({s.digest() for s in specs} | {ModelSpec().digest()}) == 6
    for spec in specs:
        assert ModelSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec


def test_a_prescription_is_part_of_the_spec_and_only_when_given():
    from dynamics.prescribed import Prescription
    base = ModelSpec()
    held = base.with_(prescription=Prescription.held("theta"))
    # no prescription: the record and the digest are what they were before the field existed
    assert "prescription" not in base.to_dict() and '"prescription"' not in base.canonical_json()
    assert held.digest() != base.digest() and held != base
    data = json.loads(json.dumps(held.to_dict()))
    assert data["prescription"]["angles"] == {"theta": {"constant": 0.0, "cos": [], "sin": []}}
    again = ModelSpec.from_dict(data)
    assert again == held and again.digest() == held.digest() and pickle.loads(pickle.dumps(held)) == held
    model = held.build()
    assert model.prescription == held.prescription and model.passive_states == (0, 2, 3, 5)
    assert ModelSpec.of(model) == held
    # the source text names where a motion comes from; it is not part of the model
    relabelled = base.with_(prescription=Prescription.held("theta", source="another label"))
    assert relabelled == held and relabelled.digest() == held.digest()
    with pytest.raises(TypeError, match="prescription"):
        ModelSpec(prescription={"theta": 0})
