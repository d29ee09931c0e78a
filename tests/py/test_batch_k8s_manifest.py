"""The Kubernetes Indexed Job of docs/batch.md, read out of the page (issue 27): it parses as YAML
and is a batch/v1 Job with completionMode Indexed whose fields all exist in the Job API, whose
command takes its shard from JOB_COMPLETION_INDEX and whose shard count equals `completions`.
No cluster runs it (the page says so); this checks its shape only. Needs python3-yaml."""
import os
import re
import sys

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


# The fields of the batch/v1 API objects the manifest may use (Kubernetes 1.30 reference):
# a key outside these is a typo the API server would reject (or, worse, drop).
JOB = {"apiVersion", "kind", "metadata", "spec"}
METADATA = {"name", "namespace", "labels", "annotations", "generateName"}
JOB_SPEC = {"completionMode", "completions", "parallelism", "backoffLimit", "backoffLimitPerIndex",
            "maxFailedIndexes", "activeDeadlineSeconds", "ttlSecondsAfterFinished", "template",
            "selector", "manualSelector", "suspend", "podFailurePolicy", "podReplacementPolicy"}
TEMPLATE = {"metadata", "spec"}
POD_SPEC = {"restartPolicy", "containers", "initContainers", "volumes", "nodeSelector", "tolerations",
            "affinity", "serviceAccountName", "securityContext", "imagePullSecrets", "priorityClassName",
            "terminationGracePeriodSeconds", "runtimeClassName"}
CONTAINER = {"name", "image", "command", "args", "env", "envFrom", "resources", "volumeMounts",
             "workingDir", "imagePullPolicy", "securityContext"}
RESOURCES = {"limits", "requests"}
VOLUME_MOUNT = {"name", "mountPath", "readOnly", "subPath"}
VOLUME = {"name", "persistentVolumeClaim", "emptyDir", "hostPath", "configMap", "secret", "nfs"}
PVC_SOURCE = {"claimName", "readOnly"}


def only(obj, allowed, where):
    extra = sorted(set(obj) - allowed) if isinstance(obj, dict) else None
    check(isinstance(obj, dict) and not extra, f"{where}: fields of the API ({'not a mapping' if extra is None else extra or 'all known'})")


def manifest_from_doc(doc_text):
    m = re.search(r"### Kubernetes Indexed Job\s*\n+```yaml\n(.*?)\n```", doc_text, re.S)
    return m.group(1) if m else None


def main():
    src = os.environ.get("HAPTIC_SOURCE", os.path.join(os.path.dirname(__file__), "..", ".."))
    try:
        import yaml
    except ImportError:
        print("FAIL: python3-yaml is missing (tools/packages.txt)")
        return 1
    doc = open(os.path.join(src, "docs", "batch.md"), encoding="utf-8").read()
    text = manifest_from_doc(doc)
    check(text is not None, "docs/batch.md has a ```yaml block under '### Kubernetes Indexed Job'")
    if text is None:
        return 1
    try:
        docs = list(yaml.safe_load_all(text))
    except yaml.YAMLError as e:
        check(False, f"the manifest parses as YAML: {e}")
        return 1
    check(len(docs) == 1, f"one YAML document ({len(docs)})")
    job = docs[0]
    only(job, JOB, "Job")
    check(job.get("apiVersion") == "batch/v1" and job.get("kind") == "Job",
          f"apiVersion batch/v1, kind Job ({job.get('apiVersion')}, {job.get('kind')})")
    only(job.get("metadata"), METADATA, "metadata")
    spec = job.get("spec", {})
    only(spec, JOB_SPEC, "spec")
    check(spec.get("completionMode") == "Indexed", f"completionMode: Indexed ({spec.get('completionMode')})")
    n = spec.get("completions")
    check(isinstance(n, int) and n > 0, f"completions is a positive integer ({n})")
    check(isinstance(spec.get("parallelism"), int) and 0 < spec["parallelism"] <= (n or 0),
          f"0 < parallelism <= completions ({spec.get('parallelism')})")
    check(isinstance(spec.get("backoffLimit"), int) and spec["backoffLimit"] >= 0, "backoffLimit >= 0")
    tpl = spec.get("template", {})
    only(tpl, TEMPLATE, "spec.template")
    pod = tpl.get("spec", {})
    only(pod, POD_SPEC, "spec.template.spec")
    # A Job's pods may only restart OnFailure or Never (the API server refuses Always).
    check(pod.get("restartPolicy") in ("OnFailure", "Never"), f"restartPolicy OnFailure or Never ({pod.get('restartPolicy')})")
    containers = pod.get("containers", [])
    check(isinstance(containers, list) and len(containers) == 1, "one container")
    volumes = {v.get("name"): v for v in pod.get("volumes", [])}
    for i, v in enumerate(pod.get("volumes", [])):
        only(v, VOLUME, f"volumes[{i}]")
        if "persistentVolumeClaim" in v:
            only(v["persistentVolumeClaim"], PVC_SOURCE, f"volumes[{i}].persistentVolumeClaim")
    for c in containers:
        only(c, CONTAINER, "containers[0]")
        only(c.get("resources", {}), RESOURCES, "containers[0].resources")
        for j, m in enumerate(c.get("volumeMounts", [])):
            only(m, VOLUME_MOUNT, f"containers[0].volumeMounts[{j}]")
            check(m.get("name") in volumes, f"volumeMounts[{j}] {m.get('name')} names a volume")
        cmd = c.get("command", []) + c.get("args", [])
        check(all(isinstance(x, str) for x in cmd), "command and args are strings")
        line = " ".join(cmd)
        check(c.get("command", [])[:2] == ["/bin/sh", "-c"] and len(c.get("args", [])) == 1,
              "a shell runs the one argument (so ${JOB_COMPLETION_INDEX} is expanded)")
        check("haptic batch" in line, "the command runs haptic batch")
        m = re.search(r'--shard\s+"?\$\{?JOB_COMPLETION_INDEX\}?/(\d+)"?', line)
        check(m is not None, f"--shard takes its index from JOB_COMPLETION_INDEX: {line}")
        if m:
            check(int(m.group(1)) == n, f"the shard count in the command ({m.group(1)}) equals completions ({n})")
        mounts = [m.get("mountPath") for m in c.get("volumeMounts", [])]
        for flag in ("--manifest", "--weights", "--out"):
            fm = re.search(flag + r"\s+(\S+)", line)
            check(fm is not None and any(fm.group(1).startswith(p + "/") for p in mounts),
                  f"{flag} lies on a mounted volume ({fm.group(1) if fm else 'missing'}, mounts {mounts})")
    check("not** been run on a Kubernetes cluster" in doc, "the page says plainly that it was not run on a cluster")
    if failures:
        print(f"{len(failures)} failure(s)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
