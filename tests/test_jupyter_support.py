"""The browser-test harness itself: a widget clicked in real JupyterLab reaches the kernel."""
import pytest

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def test_widget_click_runs_the_callback_in_the_kernel(jupyterlab):
    path = jupyterlab.write_notebook("scratch/harness.ipynb", [
        "import ipywidgets as w, breathless_kit, os\n"
        "out = w.Output()\n"
        "clicks = []\n"
        "def on_click(_):\n"
        "    clicks.append(1)\n"
        "    with out:\n"
        "        print(f'clicked {len(clicks)} times')\n"
        "b = w.Button(description='press me')\n"
        "b.on_click(on_click)\n"
        "display(w.VBox([b, out]))",
        "print('kit from', os.path.dirname(breathless_kit.__file__).endswith('breathless_kit'), 6 * 7)",
    ])
    nb = jupyterlab.open(path)
    try:
        nb.run_all()
        nb.wait_idle()
        assert "clicked" not in nb.output_text(0)
        assert "kit from True 42" in nb.wait_for_text(1, "42")
        nb.click_button("press me", 0)
        nb.wait_for_text(0, "clicked 1 times")
        nb.click_button("press me", 0)
        nb.wait_for_text(0, "clicked 2 times")
        assert nb.execution_count(1) == 2
    finally:
        nb.close()


def test_toolbar_interrupt_stops_a_busy_cell(jupyterlab):
    path = jupyterlab.write_notebook("scratch/busy.ipynb", ["import time\ntime.sleep(120)\nprint('woke' + 'n up')"])
    nb = jupyterlab.open(path)
    try:
        nb.run_cell(0)
        nb.wait_running(0)
        nb.interrupt()
        with pytest.raises(AssertionError, match="KeyboardInterrupt"):
            nb.wait_idle(timeout=20)
        assert "woken up" not in nb.output_text(0)
    finally:
        nb.close()


def test_an_output_scrolled_out_of_view_is_read_as_a_person_sees_it(jupyterlab):
    """JupyterLab's default windowing (``contentVisibility``) does not render cells off screen: their
    ``innerText`` is empty. ``output_text`` scrolls to the output first, as a person does."""
    path = jupyterlab.write_notebook("scratch/long.ipynb", ["print('top of the notebook')"] + [
        f"print('\\n'.join('filler {k} line %d' % n for n in range(60)))" for k in range(4)])
    nb = jupyterlab.open(path)
    try:
        nb.run_all()
        nb.wait_idle()
        nb.cell(4).evaluate("el => el.scrollIntoView({block: 'end'})")   # a person reads the last output
        assert "filler 3 line 59" in nb.output_text(4)
        mode = nb.js("(p) => p.content.notebookConfig.windowingMode")
        top = nb.cell(0).locator(".jp-Cell-outputArea").first
        if mode == "contentVisibility":                 # what the harness works around: unrendered text
            nb.page.wait_for_function("el => !el.checkVisibility({contentVisibilityAuto: true})",
                                      arg=top.element_handle(), timeout=10000)
            assert top.inner_text() == ""
            assert "top of the notebook" in top.text_content()   # the output is there, not shown
        assert nb.output_text(0).strip() == "top of the notebook"
        assert top.is_visible() and top.bounding_box()["y"] >= 0   # scrolled to, on screen
    finally:
        nb.close()
