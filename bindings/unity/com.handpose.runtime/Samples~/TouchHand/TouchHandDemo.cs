// Screen touches of this device -> HandposeEstimator. Unity reports touches in pixels from
// the bottom-left corner; handpose expects view inches from the top-left (docs/unity.md).
using Handpose.Runtime.Unity;
using UnityEngine;

public sealed class TouchHandDemo : MonoBehaviour
{
    public HandposeEstimator estimator;
    [Tooltip("Used when Screen.dpi is 0 (unknown)")]
    public float fallbackDpi = 132f;  // iPad 2

    private void Update()
    {
        float dpi = Screen.dpi > 0 ? Screen.dpi : fallbackDpi;
        for (int i = 0; i < Input.touchCount && i < 5; ++i)
        {
            Touch t = Input.GetTouch(i);
            if (t.phase == TouchPhase.Ended || t.phase == TouchPhase.Canceled) continue;
            estimator.SetContact(t.fingerId, t.position.x / dpi, (Screen.height - t.position.y) / dpi);
        }
    }
}
