#!/usr/bin/env python3
"""test_inspector_browser.py - `prism serve` in a real browser.

Headless Chromium (Debian's chromium + chromium-driver, driven by
python3-selenium) loads the page of `prism serve scenes/whitted.ray`, waits
for the render, clicks the pixel over the glass sphere's centre (found from
the scene's camera and the sphere's placement in /api/scene) and checks that
the table lists an eye ray hitting that sphere, a refracted ray and a shadow
ray, that hovering a row highlights it and its ray (drawn wider), and that the
3D view drew the rays (pixels that change when the rays are hidden); that at a
desktop width (1400 px) the table is beside the 3D view and at 900 px below
it; that the page names the scene as it was given (the server runs in the
repository with `scenes/whitted.ray`); then sets 4 spp in the form and looks
at another sample of the pixel. Saves a screenshot as a test artifact
(ARTIFACT_DIR/inspector.png; docs/images/inspector.png is a copy of it). Exits 77 (skipped) with a message when Chromium, its driver or
Selenium is missing.

usage: test_inspector_browser.py PRISM_BIN SCENE ARTIFACT_DIR
"""
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

SKIP = 77


def skip(why):
    print("SKIP: " + why + " (install chromium chromium-driver python3-selenium)")
    sys.exit(SKIP)


def find(*names):
    for n in names:
        p = shutil.which(n) or (n if os.path.exists(n) else None)
        if p:
            return p
    return None


def main():
    prism, scene, artifacts = sys.argv[1], sys.argv[2], sys.argv[3]
    chromium = find("chromium", "/usr/bin/chromium", "chromium-browser")
    driver_bin = find("chromedriver", "/usr/bin/chromedriver")
    if not chromium:
        skip("no Chromium found")
    if not driver_bin:
        skip("no chromedriver found")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
        from selenium.webdriver.common.action_chains import ActionChains
        from selenium.webdriver.common.by import By
    except ImportError:
        skip("python3-selenium is not installed")
    os.makedirs(artifacts, exist_ok=True)

    # The scene as a user names it: relative, from the repository (scenes/..).
    scene = os.path.abspath(scene)
    root = os.path.dirname(os.path.dirname(scene))
    given = os.path.relpath(scene, root)
    tools = (webdriver, Options, Service, ActionChains, By, chromium, driver_bin)
    with_server(prism, root, [given, "--width", "320"],
                lambda base: run_browser(base, artifacts, *tools, given))
    # Rain and photons have their own kinds, rows and colours in the view.
    with_server(prism, root, ["scenes/rainbow.ray", "--width", "64"],
                lambda base: check_kind_drawn(base, *tools, 20, 10, "medium", 0x00e5d0))
    with_server(prism, root, ["scenes/caustic.ray", "--width", "64", "--caustics", "--photons", "20000",
                              "--passes", "2"],
                lambda base: check_kind_drawn(base, *tools, 16, 23, "photon", 0xff8a00))
    print("ok")


def with_server(prism, root, args, fn):
    """Runs fn(base URL) against `prism serve ARGS` (from root); checks that SIGINT ends it with 130."""
    errlog = tempfile.NamedTemporaryFile(prefix="prism-serve-", suffix=".txt", delete=False)
    server = subprocess.Popen([os.path.abspath(prism), "serve"] + args + ["--port", "0"],
                              stdout=subprocess.DEVNULL, stderr=errlog, cwd=root)
    port = None
    try:
        for _ in range(200):  # 20 s
            with open(errlog.name) as f:
                m = re.search(r"http://127\.0\.0\.1:(\d+)/", f.read())
            if m:
                port = int(m.group(1))
                break
            if server.poll() is not None:
                break
            time.sleep(0.1)
        assert port, "the server printed no URL: " + open(errlog.name).read()
        fn("http://127.0.0.1:%d" % port)
    finally:
        server.send_signal(signal.SIGINT)
        try:
            rc = server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
            rc = -1
        os.unlink(errlog.name)
    assert rc == 130, "prism serve exited %s after SIGINT, not 130" % rc


def glass_sphere_pixel(scene, width, height):
    """Pixel (x from the left, y from the top) of the transmissive sphere's centre."""
    glass = [o for o in scene["objects"] if o["kind"] == "sphere" and max(o["transmissive"]) > 0]
    assert glass, "no glass sphere in the scene"
    g = glass[0]
    m = g["to_world"]
    centre = [m[3], m[7], m[11]]
    c = scene["camera"]
    look, up, eye = c["look"], c["up"], c["position"]

    def sub(a, b): return [a[i] - b[i] for i in range(3)]
    def dot(a, b): return sum(a[i] * b[i] for i in range(3))
    def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    def scale(a, s): return [x * s for x in a]

    # camera.h: dir = look + (x - 0.5) u + (y - 0.5) v, u = (up x -look) h aspect, v = up h
    h = 2 * math.tan(math.radians(c["fov"]) / 2) if c["fov"] > 0 else 1.0
    u = scale(cross(up, scale(look, -1)), h * c["aspect"])
    v = scale(up, h)
    d = sub(centre, eye)
    det = dot(look, cross(u, v))
    lam = dot(d, cross(u, v)) / det
    a = dot(look, cross(d, v)) / det / lam
    b = dot(look, cross(u, d)) / det / lam
    x = int((a + 0.5) * width)
    y = height - 1 - int((b + 0.5) * height)
    return g["id"], x, y


def wait_for(what, fn, seconds):
    t0 = time.time()
    while time.time() - t0 < seconds:
        v = fn()
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError("timed out waiting for " + what)


def rect(drv, element_id):
    return drv.execute_script("const r = document.getElementById(arguments[0]).getBoundingClientRect();"
                              "return [r.left, r.top, r.right, r.bottom];", element_id)


def open_page(base, webdriver, Options, Service, chromium, driver_bin):
    """Headless Chromium on the page, once the render is done and shown."""
    opts = Options()
    opts.binary_location = chromium
    for a in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1200",
              "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--ignore-gpu-blocklist",
              "--disable-extensions", "--no-first-run", "--proxy-server=direct://", "--proxy-bypass-list=*"]:
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(driver_bin), options=opts)
    try:
        drv.set_page_load_timeout(30)
        drv.get(base + "/")
        wait_for("the image", lambda: drv.execute_script(
            "const s = window.prismInspector && window.prismInspector.state.status;"
            "return s && s.done && document.getElementById('render').dataset.ready === '1' &&"
            " document.getElementById('render').dataset.key === s.image_generation + '.' + s.image_pass;"), 120)
    except BaseException:
        drv.quit()
        raise
    return drv


def click_pixel(drv, ActionChains, By, px, py):
    """Clicks pixel (px, py) of the render and waits for its tree (or a neighbour's)."""
    status = drv.execute_script("return window.prismInspector.state.status;")
    W, H = status["options"]["width"], status["options"]["height"]
    img = drv.find_element(By.ID, "render")
    cw, ch = img.size["width"], img.size["height"]
    # Selenium 4 offsets are from the element's centre.
    ox = (px + 0.5) / W * cw - cw / 2
    oy = (py + 0.5) / H * ch - ch / 2
    ActionChains(drv).move_to_element_with_offset(img, int(round(ox)), int(round(oy))).click().perform()
    wait_for("the tree", lambda: drv.execute_script(
        "const t = window.prismInspector.state.tree; return t && Math.abs(t.pixel.x - %d) <= 1 &&"
        " Math.abs(t.pixel.y - %d) <= 1 && document.querySelectorAll('#rays tbody tr').length === t.rays.length;"
        % (px, py)), 60)  # whole CSS pixels: the click may land on a neighbour of the pixel
    return drv.execute_script("const t = window.prismInspector.state.tree; return [t.pixel.x, t.pixel.y];")


def check_kind_drawn(base, webdriver, Options, Service, ActionChains, By, chromium, driver_bin, px, py, kind, colour):
    """A pixel whose tree has rays of this kind: rows for them, lines of its colour in the view."""
    drv = open_page(base, webdriver, Options, Service, chromium, driver_bin)
    try:
        click_pixel(drv, ActionChains, By, px, py)
        rows = drv.find_elements(By.CSS_SELECTOR, "#rays tbody tr[data-kind=%s]" % kind)
        assert rows, "no %s rows in the table" % kind
        ids = [int(r.get_attribute("data-ray")) for r in rows]
        colours = drv.execute_script("return arguments[0].map((id) => window.prismInspector.view.lineColour(id));", ids)
        assert all(c == colour for c in colours), (kind, colours)
        changed = drv.execute_script("return window.prismInspector.view.rayPixelCount();")
        assert changed > 50, "the rays changed only %d pixels of the 3D view" % changed
        print("%s: %d %s rows drawn in #%06x, %d pixels of lines" % (base, len(rows), kind, colour, changed))
    except BaseException:
        drv.save_screenshot(os.path.join(os.environ.get("TMPDIR", "/tmp"), "inspector-%s-failure.png" % kind))
        raise
    finally:
        drv.quit()


def run_browser(base, artifacts, webdriver, Options, Service, ActionChains, By, chromium, driver_bin, given):
    drv = open_page(base, webdriver, Options, Service, chromium, driver_bin)
    try:
        with urllib.request.urlopen(base + "/api/scene", timeout=10) as r:
            scene = json.load(r)
        status = drv.execute_script("return window.prismInspector.state.status;")
        W, H = status["options"]["width"], status["options"]["height"]
        glass_id, px, py = glass_sphere_pixel(scene, W, H)
        px, py = click_pixel(drv, ActionChains, By, px, py)
        rows = drv.find_elements(By.CSS_SELECTOR, "#rays tbody tr")
        cells = [[td.text for td in r.find_elements(By.TAG_NAME, "td")] for r in rows]
        kinds = [r.get_attribute("data-kind") for r in rows]
        assert kinds[0] == "eye", kinds
        assert ("sphere #%d" % glass_id) in cells[0][2], "the eye ray hits %r, not the glass sphere" % cells[0][2]
        assert "refracted" in kinds, kinds
        assert "shadow" in kinds, kinds
        shown = drv.find_element(By.ID, "scene-name").text
        assert shown == given, "the page names the scene %r, not %r as given" % (shown, given)
        # At a desktop width the table is beside the 3D view, not below it.
        view, table = rect(drv, "view"), rect(drv, "table-wrap")
        assert table[0] >= view[2] and table[1] < view[3], ("table", table, "view", view)
        # Hovering a row highlights its ray (the row too, and its numbers below).
        refr = rows[kinds.index("refracted")]
        refr_id = int(refr.get_attribute("data-ray"))
        width_before = drv.execute_script("return window.prismInspector.view.lineWidth(%d);" % refr_id)
        ActionChains(drv).move_to_element(refr).perform()
        wait_for("the highlight", lambda: "hover" in (refr.get_attribute("class") or ""), 5)
        assert drv.execute_script("return window.prismInspector.view.highlighted;") == refr_id
        width_on = drv.execute_script("return window.prismInspector.view.lineWidth(%d);" % refr_id)
        assert width_on > width_before, (width_before, width_on)
        detail = drv.find_element(By.ID, "ray-detail").text
        assert detail.startswith("#%d refracted" % refr_id) and "n1" in detail, detail
        drawn = drv.execute_script("return window.prismInspector.view.raysDrawn;")
        changed = drv.execute_script("return window.prismInspector.view.rayPixelCount();")
        assert drawn == len(rows), (drawn, len(rows))
        assert changed > 200, "the rays changed only %d pixels of the 3D view" % changed
        ActionChains(drv).move_to_element(drv.find_element(By.ID, "tree-summary")).perform()
        wait_for("the highlight to go", lambda: "hover" not in (refr.get_attribute("class") or ""), 5)
        ActionChains(drv).move_to_element(refr).perform()  # the screenshot shows a highlighted ray
        wait_for("the highlight", lambda: "hover" in (refr.get_attribute("class") or ""), 5)
        shot = os.path.join(artifacts, "inspector.png")
        drv.save_screenshot(shot)
        ActionChains(drv).move_to_element(drv.find_element(By.ID, "tree-summary")).perform()
        # Narrower than a desktop: one column, the table below the 3D view.
        drv.set_window_size(900, 1200)
        wait_for("one column", lambda: rect(drv, "table-wrap")[1] >= rect(drv, "view")[3], 10)
        drv.set_window_size(1400, 1200)
        print("clicked pixel (%d, %d) over sphere #%d: %d rays (%s), %d pixels of lines; screenshot %s"
              % (px, py, glass_id, len(rows), ", ".join(sorted(set(kinds))), changed, shot))
        # The options form: 4 spp restarts the render and the tree has 4 samples; the
        # sample box shows another one.
        spp = drv.find_element(By.NAME, "spp")
        spp.clear()
        spp.send_keys("4")
        drv.find_element(By.CSS_SELECTOR, "#options button").click()
        wait_for("4 samples", lambda: drv.execute_script(
            "const t = window.prismInspector.state.tree; return t && t.pixel.samples === 4;"), 30)
        drv.execute_script("const e = document.getElementById('sample'); e.value = 3;"
                           "e.dispatchEvent(new Event('change'));")
        wait_for("sample 3", lambda: drv.execute_script(
            "const t = window.prismInspector.state.tree; return t && t.pixel.sample === 3 && t.rays[0].kind === 'eye';"),
            30)
        wait_for("the 4 spp render", lambda: drv.execute_script(
            "const s = window.prismInspector.state.status; return s.done && s.options.spp === 4;"), 90)
        severe = [l for l in drv.get_log("browser") if l["level"] == "SEVERE" and "favicon" not in l["message"]]
        assert not severe, severe
    except BaseException:
        drv.save_screenshot(os.path.join(artifacts, "inspector-failure.png"))
        print("browser log:", drv.get_log("browser"))
        raise
    finally:
        drv.quit()


if __name__ == "__main__":
    main()
